"""Property-based fuzz of study files (Hypothesis): whatever the keys and values, a study is either valid
and planned, or refused with one line naming the file -- never another exception, never a traceback, and a
refused study never touches the runs already in the store."""
import copy
import hashlib
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from engine import plan as plan_mod, study as study_mod
from engine.errors import StudyError

HERE = Path(__file__).parent
BASE = {"study": {"name": "fuzz"},
        "initial": {"family": "normal_modes", "energy": [0.3, 0.9], "replicas": 2, "seed": 1},
        "integrate": {"dt": 0.01, "duration": 100.0},
        "observe": {"msd": {"segment": 50.0}},
        "run": {"n_boot": 10}}
KEYS = {
    "study": ["name", "description", "colour"],
    "model": ["masses", "stiffness", "rest_lengths"],
    "initial": ["family", "amplitudes", "phases", "energy", "states_per_energy", "replicas", "perturbation", "seed",
                "allow_collisions", "grid", "pair_share", "psi2"],
    "integrate": ["dt", "duration", "integrator", "precision", "arch", "sample_stride", "slice_steps", "substeps"],
    "observe.msd": ["segment", "n_lags", "max_lag", "moments", "window"],
    "observe.multitau": ["p", "levels", "moments", "window"],
    "observe.bouts": ["window", "max_length", "t_min", "scan_from", "gof_samples"],
    "observe.lyapunov": ["d0", "renorm"],
    "observe.series": ["stride", "groups", "capacity", "until"],
    "observe.poincare": ["surface", "value", "capacity", "max_points", "min_interval", "until"],
    "run": ["chunk_size", "n_boot", "checkpoint_every"],
}
PATHS = [(section, key) for section, keys in KEYS.items() for key in keys]
SCALARS = st.one_of(
    st.integers(min_value=-2**40, max_value=2**40), st.sampled_from([0, 1, 2, 3, 2**31, 10**12]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -1.0, 1e-300, 1e300, 0.5, 2.5, 1e30]),
    st.text(max_size=6), st.sampled_from(["verlet", "cuda", "f32", "w3", "energy_shell", "microcanonical", "section"]),
    st.booleans())
GRID_AXIS = st.fixed_dictionaries({"parameter": st.sampled_from(["energy", "phase_difference", "psi1", "J1_over_J2",
                                                                 "amplitude_ratio", "mass"])},
                                  optional={"values": st.lists(SCALARS, max_size=4), "start": SCALARS, "stop": SCALARS,
                                            "num": SCALARS})
PLAUSIBLE = st.one_of(st.floats(0.001, 1e4), st.integers(1, 2000), st.sampled_from([1e-8, 0.05, 0.5, 1.2, 1.9, 2.5, 100.0]))
"""Numbers of the right kind and a plausible size, so that many mutated studies are valid and get planned."""
VALUES = st.one_of(PLAUSIBLE, PLAUSIBLE, PLAUSIBLE, SCALARS, st.lists(PLAUSIBLE, min_size=1, max_size=4),
                   st.lists(SCALARS, max_size=4), st.lists(st.floats(0.01, 3.0), min_size=3, max_size=3),
                   st.lists(GRID_AXIS, max_size=3), st.dictionaries(st.text(max_size=3), SCALARS, max_size=2))
MUTATIONS = st.lists(st.tuples(st.sampled_from(PATHS), VALUES), min_size=1, max_size=2)
SOURCE = "fuzz.toml"
TEXT_KEYS = {"name", "description", "family", "integrator", "precision", "arch", "surface"}
"""The keys whose value is text (or a name from a list); every other key is a number, a list or a table."""


def mutated(mutations) -> dict:
    raw = copy.deepcopy(BASE)
    for (section, key), value in mutations:
        table = raw
        for part in section.split("."):
            table = table.setdefault(part, {})
        table[key] = value
    return raw


def assert_one_line(error: Exception) -> None:
    text = str(error)
    assert text.startswith(SOURCE) and "\n" not in text and "Traceback" not in text, text


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(MUTATIONS)
def test_any_study_is_valid_or_refused_in_one_line(mutations):
    """...and nothing is coerced: a boolean is accepted only for the one switch (allow_collisions), a
    string only where text or a name is asked for."""
    raw = mutated(mutations)
    try:
        study = study_mod.parse(raw, SOURCE)
    except StudyError as e:
        assert_one_line(e)
        return
    for (section, key), value in mutations:
        if isinstance(value, bool):
            assert key == "allow_collisions", (section, key, value)
        if isinstance(value, str):
            assert key in TEXT_KEYS, (section, key, value)
    if len(study.groups()) * study.initial.replicas > 20_000:
        return  # valid; planning a large one is the memory check's business, tested apart
    try:
        plan_mod.plan(study, SOURCE)
    except StudyError as e:
        assert_one_line(e)
    except ValueError as e:  # the CLI names the file before these (engine.cli.cmd_run)
        assert "\n" not in str(e), str(e)


def _digest(root: Path) -> dict:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(root.rglob("*"))
            if p.is_file()}


def test_refused_files_leave_the_store_alone(tmp_path):
    """Binary, truncated and absurd study files against a store with a complete run: one line each and
    not one byte of the store changed."""
    store = tmp_path / "store"
    ok = subprocess.run([sys.executable, "-m", "engine.cli", "run", str(HERE / "studies" / "tiny.toml"), "--store",
                         str(store), "--quiet"], capture_output=True, text=True, timeout=600)
    assert ok.returncode == 0, ok.stderr
    before = _digest(store)
    files = {"binary.toml": bytes(range(256)) * 4, "truncated.toml": b"[study]\nname = 'x'\n[initial\nenergy = [0.3",
             "huge.toml": b"[study]\nname = 'tiny'\n[initial]\nstates_per_energy = 100000000\nfamily = 'microcanonical'\n"
                          b"energy = [0.3]\n",
             "nan.toml": b"[study]\nname = 'tiny'\n[integrate]\ndt = nan\n"}
    for name, content in files.items():
        path = tmp_path / name
        path.write_bytes(content)
        out = subprocess.run([sys.executable, "-m", "engine.cli", "run", str(path), "--store", str(store), "--quiet"],
                             capture_output=True, text=True, timeout=600)
        lines = [ln for ln in out.stderr.splitlines() if ln.strip()]
        assert out.returncode == 2 and len(lines) == 1 and "Traceback" not in out.stderr, (name, out.stderr)
    assert _digest(store) == before



@pytest.mark.parametrize("section, key, value, expect", [
    ("initial", "replicas", True, "valid integer"), ("integrate", "dt", "0.01", "valid number"),
    ("run", "chunk_size", 1e3, "valid integer"), ("initial", "allow_collisions", 1, "valid boolean"),
    ("study", "description", 5, "valid string"), ("observe.msd", "moments", [2, 1e300], "moments must lie in"),
    ("observe.multitau", "moments", [2, 17], "moments must lie in")])
def test_wrong_types_and_absurd_moment_orders_are_refused(section, key, value, expect):
    """Types were coerced (replicas = true ran 1 replica, dt = "0.01" ran) and a moment order of 1e300
    hung the kernel's compilation."""
    with pytest.raises(StudyError, match=expect):
        study_mod.parse(mutated([((section, key), value)]), SOURCE)


HUGE_GRID = """[study]
name = "huge"
[initial]
replicas = 1
[[initial.grid]]
parameter = "energy"
start = 0.1
stop = 1.0
num = 10000
[[initial.grid]]
parameter = "phase_difference"
start = 0.0
stop = 3.0
num = 10000
"""


def test_a_huge_grid_is_refused_from_its_counts_in_bounded_memory(tmp_path):
    """Two grid axes of 1e4 each (1e8 groups, within the group bound) reached 15 GB resident before the
    memory check refused them: the table was built first.  Now the counts alone are checked."""
    path = tmp_path / "huge.toml"
    path.write_text(HUGE_GRID)
    code = ("import sys; from engine import plan, study; from engine.errors import StudyError\n"
            "try:\n    plan.plan(study.load(sys.argv[1]), sys.argv[1])\nexcept StudyError as e:\n    print(e)\n"
            "print([l.split()[1] for l in open('/proc/self/status') if l.startswith('VmHWM')][0])")  # not ru_maxrss:
    # after fork and exec Linux carries the parent's peak into it
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    message, rss_kb = out.stdout.strip().splitlines()[-2:]  # after Taichi's banner
    assert "study needs about" in message and "split it" in message, out.stdout + out.stderr
    assert int(rss_kb) < 1 << 20  # under 1 GiB
