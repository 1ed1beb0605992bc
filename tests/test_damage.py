"""A store that isolates damage: damaged manifests, tables and checkpoints are named, the rest of the
store keeps working, and a damaged checkpoint is recomputed from the start of its chunk (to the same
numbers as an undamaged run)."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from engine import runner, study as study_mod
from engine.results import Checkpoint, DamagedCheckpoint, checkpoint_owner
from engine.store import Store, StoreError

HERE = Path(__file__).parent
TINY = HERE / "studies" / "tiny.toml"
THREEBODY = [sys.executable, "-m", "engine.cli"]


def cli(*args):
    return subprocess.run(THREEBODY + list(args), capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two complete runs of the tiny study in one store."""
    store = Store(tmp_path_factory.mktemp("damage"))
    paths = [runner.run(study_mod.load(TINY), store, progress=False) for _ in range(2)]
    return store, paths


@pytest.mark.parametrize("content, reason", [("[1, 2]", "not a JSON object"), ('{"study_name": "tiny", "run_id"', "JSONDecodeError"),
                                             ('{"study_name": "tiny", "run_id": "x", "progress": "half"}', "progress")])
def test_a_damaged_manifest_is_listed_as_damaged_and_the_rest_works(runs, tmp_path, content, reason):
    store, paths = runs
    root = tmp_path / "store"
    import shutil

    shutil.copytree(store.root, root)
    victim = root / paths[0].parent.name / paths[0].name / "manifest.json"
    victim.write_text(content)
    copy = Store(root)
    cat = copy.catalogue().set_index("run_id")
    assert cat.loc[paths[0].name, "status"] == "damaged" and reason in cat.loc[paths[0].name, "error"]
    assert cat.loc[paths[1].name, "status"] == "complete"
    out = cli("list", "--store", str(root))
    assert out.returncode == 0 and "damaged" in out.stdout and "complete" in out.stdout
    out = cli("show", f"tiny/{paths[0].name}", "--store", str(root))
    assert out.returncode == 2 and "damaged" in out.stderr and "Traceback" not in out.stderr
    assert cli("show", f"tiny/{paths[1].name}", "--store", str(root)).returncode == 0


def test_a_damaged_table_is_named(runs, tmp_path):
    store, paths = runs
    path = paths[1]
    table = path / "summary.parquet"
    data = table.read_bytes()
    try:
        table.write_bytes(data[: len(data) // 2])  # truncated
        with pytest.raises(StoreError, match="summary.parquet is damaged"):
            store.read_table("tiny", path.name, "summary")
        out = cli("show", f"tiny/{path.name}", "--store", str(store.root))
        assert out.returncode == 2 and "summary.parquet is damaged" in out.stderr and "Traceback" not in out.stderr
        from dashboard.data import Data

        with pytest.raises(StoreError, match="damaged"):
            Data(store.root).table(f"tiny/{path.name}", "summary")
    finally:
        table.write_bytes(data)


def checkpointed_run(tmp_path, slices=3):
    """A tiny run interrupted after some slices (the local executor runs the chunks one after another,
    20 slices each): its chunk checkpoints on disk."""
    st = study_mod.load(TINY)
    store = Store(tmp_path / "s")
    with pytest.raises(runner.Interrupted):
        runner.run(st, store, progress=False, stop_after_slices=slices)
    (path,) = [p.parent for p in store.root.glob("*/*/manifest.json")]
    chunks = sorted((path / "chunks").glob("chunk_*.npz"))
    assert chunks
    return st, store, path, chunks


@pytest.mark.parametrize("damage", ["truncate", "tamper"])
def test_a_damaged_checkpoint_is_detected_and_its_chunk_recomputed(runs, tmp_path, damage, capfd):
    """A truncated checkpoint (a BadZipFile before) and one whose samples array was changed (it used to
    resume to `complete` with other numbers) are both detected; the resume names the file, starts that
    chunk again from its initial state and ends with the numbers of an undamaged run."""
    store0, ref_paths = runs
    st, store, path, chunks = checkpointed_run(tmp_path)
    victim = chunks[0]
    if damage == "truncate":
        victim.write_bytes(victim.read_bytes()[:200])
    else:
        z = dict(np.load(victim))
        z["samples"] = z["samples"] + 100  # claims another time for the same state; the stored checksum kept
        np.savez(victim, **z)
    with pytest.raises(DamagedCheckpoint, match=victim.name):
        Checkpoint.load(victim, checkpoint_owner(st.fingerprint(), 0))
    out = runner.run(st, store, resume=True, progress=False)
    assert out == path
    assert victim.name in capfd.readouterr().err
    pd.testing.assert_frame_equal(pd.read_parquet(path / "summary.parquet"),
                                  pd.read_parquet(ref_paths[0] / "summary.parquet"))
    assert json.loads((path / "manifest.json").read_text())["status"] == "complete"


@pytest.mark.parametrize("damage", ["swapped", "reshaped"])
def test_a_checkpoint_of_another_chunk_or_shape_is_recomputed(runs, tmp_path, damage, capfd):
    """Checkpoints are tied to their study and chunk inside the checksum: two chunks' files swapped (both
    four trajectories: this resumed to wrong numbers, theta_final off by 64 rad, exit 0) are both named,
    moved aside and recomputed; a checkpoint of the right chunk but another shape with a valid checksum
    (it failed every resume and was never moved aside) likewise."""
    store0, ref_paths = runs
    st, store, path, chunks = checkpointed_run(tmp_path, slices=45)  # chunks 0 and 1 complete, chunk 2 begun
    one, two = (path / "chunks" / f"chunk_0000{i}.npz" for i in (1, 2))
    if damage == "swapped":
        a, b = one.read_bytes(), two.read_bytes()
        one.write_bytes(b)
        two.write_bytes(a)
        victims = [one, two]
    else:
        owner = checkpoint_owner(st.fingerprint(), 1)
        c = Checkpoint.load(one, owner)
        small = Checkpoint(**{k: getattr(c, k)[:0] for k in Checkpoint.DEVICE}, samples=c.samples)
        with open(one, "wb") as f:
            small.write(f, owner)  # a valid checksum for the wrong shape
        victims = [one]
    runner.run(st, store, resume=True, progress=False)
    err = capfd.readouterr().err
    assert all(f"{v.name}: checkpoint of" in err and "recomputed" in err for v in victims), err
    pd.testing.assert_frame_equal(pd.read_parquet(path / "summary.parquet"),
                                  pd.read_parquet(ref_paths[0] / "summary.parquet"))
    pd.testing.assert_frame_equal(pd.read_parquet(path / "trajectories.parquet"),
                                  pd.read_parquet(ref_paths[0] / "trajectories.parquet"))


@pytest.fixture
def tmpfs(tmp_path):
    """Mount a small tmpfs (root only; skipped elsewhere) and unmount it afterwards."""
    mounted = []

    def mount(name: str, options: str) -> Path:
        where = tmp_path / name
        where.mkdir()
        if subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True).returncode:
            pytest.skip("cannot mount a tmpfs here (needs root)")
        mounted.append(where)
        return where

    yield mount
    for where in mounted:
        subprocess.run(["umount", str(where)], capture_output=True)


@pytest.mark.parametrize("options, reason", [("size=64k", "No space left on device"), ("size=1m,ro", "Read-only file system")])
def test_a_full_or_read_only_store_fails_in_one_line(tmpfs, options, reason):
    store = tmpfs("store", options) / "results"
    out = cli("run", str(TINY), "--store", str(store), "--quiet")
    lines = [ln for ln in out.stderr.splitlines() if ln.strip() and not ln.startswith("[Taichi]")]
    assert out.returncode == 2 and len(lines) == 1 and "Traceback" not in out.stderr, out.stderr
    assert reason in lines[0] and str(store) in lines[0]
