"""The reproduction report: its claim modules registered (one module and one test file each), and the
report written from real runs in a store (HTML, Markdown, the command, damaged tables)."""
import math
import subprocess
import sys
from pathlib import Path

import pytest

from engine import runner, study as study_mod
from engine.store import Store
from reproduction import claims
from reproduction.claims import AGREES, DISAGREES, NO_DATA

ROOT = Path(__file__).parent.parent


def test_every_claim_module_is_registered_once_with_its_test_file():
    """The claims seam: a claim is one module of reproduction/claims (registered, in the report's order)
    and one test file tests/claims/test_<module>_claims.py."""
    modules = sorted(p.stem for p in (ROOT / "reproduction" / "claims").glob("*.py")
                     if p.stem not in ("__init__", "base", "features"))
    assert sorted(h.name for h in claims.REGISTRY) == modules
    assert len({h.name for h in claims.REGISTRY}) == len(claims.REGISTRY)
    for name in modules + ["features"]:
        assert (ROOT / "tests" / "claims" / f"test_{name}_claims.py").exists(), name
    assert all(h.studies for h in claims.REGISTRY)


# ----------------------------------------------------------------------------- the report from real runs

LOW_ENERGY = {
    "study": {"name": "paper_low_energy"},
    "initial": {"family": "shape_modes", "amplitudes": [0.1, 0.1, 0.02], "phases": [0, 0, 0], "replicas": 1,
                "grid": [{"parameter": "amplitude_ratio", "values": [0.1, 1.0, math.sqrt(3)]},
                         {"parameter": "phase_difference", "values": [math.pi / 2, math.pi, 3 * math.pi / 2]}]},
    "integrate": {"dt": 0.01, "duration": 2000.0},
    "observe": {"msd": {"segment": 500.0, "window": [10.0, 100.0]}, "poincare": {"surface": "w3"}},
    "run": {"n_boot": 20},
}


@pytest.fixture(scope="module")
def report_store(tmp_path_factory):
    """A store with a real (short) paper_low_energy run and two paper_robustness-style runs (dt 0.01, 0.005)."""
    root = tmp_path_factory.mktemp("report")
    store = Store(root / "store")
    runner.run(study_mod.parse(LOW_ENERGY), store, progress=False)
    robust = {"study": {"name": "paper_robustness"},
              "initial": {"energy": [0.2, 1.3], "replicas": 4, "seed": 3},
              "integrate": {"dt": 0.01, "duration": 4000.0},
              "observe": {"msd": {"segment": 1000.0, "window": [10.0, 200.0]}}, "run": {"n_boot": 50}}
    runner.run(study_mod.parse(robust), store, progress=False)
    robust["integrate"]["dt"] = 0.005  # a runtime parameter: the same compiled kernel
    runner.run(study_mod.parse(robust), store, progress=False)
    return store


def test_report_from_real_runs(report_store, tmp_path):
    """Real runs: eq. constVel and the fixed points agree at A = 0.1 (T = 2000), the robustness claim
    compares the two time steps, the studies that were not run are listed as 'no data'; the HTML is
    self-contained and the Markdown block replaces only the marked part of a file."""
    from reproduction import report

    runs = report.select_runs(report_store)
    assert set(runs.keys()) == {"paper_low_energy", "paper_robustness"} and len(runs.all("paper_robustness")) == 2
    rep = report.build(runs)
    by_topic = {}
    for c in rep.claims:
        by_topic.setdefault(c.topic, []).append(c)
    assert by_topic["low energy"][0].verdict == AGREES, by_topic["low energy"][0].ours
    assert [c.verdict for c in by_topic["sections"][:3]] == [AGREES] * 3, [c.ours for c in by_topic["sections"]]
    assert by_topic["robustness"][0].verdict in (AGREES, DISAGREES) and "dt=0.005" in by_topic["robustness"][0].ours
    assert all(c.verdict == NO_DATA for t in ("regimes", "MSD example", "Levy walk", "spectra") for c in by_topic[t])

    page = report.to_html(rep)
    assert "<script src=" not in page and "plotly" in page.lower() and page.count("class=\"plotly-graph-div\"") >= 2
    doc = tmp_path / "REPRO.md"
    doc.write_text(f"# Title\n\nkept text\n\n{report.BEGIN}\nold table\n{report.END}\n\nafter\n")
    report.write_markdown(rep, doc)
    text = doc.read_text()
    assert "kept text" in text and "after" in text and "old table" not in text
    assert text.count("| low energy |") == 1 and "**agrees**" in text


def test_report_command(report_store, tmp_path):
    out = tmp_path / "r.html"
    cmd = [sys.executable, "-m", "engine.cli", "report", "--store", str(report_store.root), "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert out.stat().st_size > 1_000_000  # plotly.js inlined
    assert "| low energy |" in done.stdout and done.stdout.strip().endswith(str(out))
    bad = subprocess.run(cmd[:-2] + ["nosuchstudy"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "no completed run of 'nosuchstudy'" in bad.stderr and "Traceback" not in bad.stderr




def test_a_damaged_table_is_no_data_and_named(report_store, tmp_path):
    """A run whose summary is truncated: its claims say no data, and the report names the damaged table
    (on stderr and in both outputs) instead of treating it as missing."""
    import shutil

    from reproduction import report

    root = tmp_path / "store"
    shutil.copytree(report_store.root, root)
    store = Store(root)
    (path,) = [p for p in store.run_dirs() if p.parent.name == "paper_low_energy"]
    table = path / "summary.parquet"
    table.write_bytes(table.read_bytes()[:300])
    rep = report.build(report.select_runs(store))
    low = [c for c in rep.claims if c.topic == "low energy"]
    assert [c.verdict for c in low] == [NO_DATA] and any("summary.parquet is damaged" in p for p in rep.problems)
    assert "Damaged tables" in report.to_markdown(rep) and "Damaged tables" in report.to_html(rep)
    out = subprocess.run([sys.executable, "-m", "engine.cli", "report", "--store", str(root), "--out",
                          str(tmp_path / "r.html")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and "summary.parquet is damaged" in out.stderr and "no data" in out.stderr


def test_paper_size_store_goes_beside_the_cpu_size_one(report_store, tmp_path):
    """--paper-size: the claims of a second store's *_full runs in their own column, matched row by row
    with the CPU-size claims, both verdicts shown; claims the paper-size store has no data for stay empty."""
    from reproduction import report

    big = Store(tmp_path / "big")
    runner.run(study_mod.parse({**LOW_ENERGY, "study": {"name": "paper_low_energy_full"},
                                "integrate": {"dt": 0.01, "duration": 4000.0}}), big, progress=False,
               overrides=["integrate.duration=4000.0"])  # as `threebody run --set` records them
    cpu, paper = report.build(report.select_runs(report_store)), report.build(report.select_runs(big, full=True))
    rows = report.paired(cpu, paper)
    low = [(c, p) for c, p in rows if c is not None and c.topic == "low energy"]
    assert low and low[0][1] is not None and low[0][1].verdict == AGREES
    assert all(p is None for c, p in rows if c is not None and c.topic == "robustness")  # no paper-size run
    text = report.to_markdown(cpu, paper)
    assert "| ours, CPU size | ours, paper size |" in text and "**agrees** / **agrees**" in text
    assert "Runs, paper size: `paper_low_energy_full/" in text
    assert "run with --set integrate.duration=4000.0" in text  # a run changed from its study file says so
    # and, cut down from studies/paper_low_energy_full.toml, is warned about (T = 4000 of the file's)
    assert "**Warning**: claims are judged on runs cut down by --set" in text
    assert f"T = 4000 of {study_mod.load(ROOT / 'studies' / 'paper_low_energy_full.toml').integrate.duration:g}" in text
    assert "cut down by --set" in report.to_html(cpu, paper)
    assert "cut down" not in report.to_markdown(cpu)  # the CPU-size runs are the study files as written
    assert "paper size" in report.to_html(cpu, paper)
    out = tmp_path / "r.html"
    cmd = [sys.executable, "-m", "engine.cli", "report", "--store", str(report_store.root), "--paper-size",
           str(big.root), "--out", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and "**agrees** / **agrees**" in done.stdout, done.stderr
    assert "warning: paper_low_energy_full/" in done.stderr and "is cut down from" in done.stderr
    missing = subprocess.run(cmd[:-4] + ["--paper-size", str(tmp_path / "none"), "--out", str(out)],
                             capture_output=True, text=True, timeout=300)
    assert missing.returncode == 2 and "no such store" in missing.stderr


PAPER_SIZE = ROOT / "data" / "paper-size"
"""The paper-size dataset the repository ships (data/paper-size/README.md)."""


def test_the_shipped_paper_size_dataset_is_judged_beside_the_cpu_size_runs(report_store, tmp_path):
    """A fresh clone shows paper-size results without rerunning: the alpha(E) claims are judged on the
    shipped paper_alpha_energy_full run (T = 1e7, the study file as written: no run is cut down); the
    report command takes the dataset as --paper-size."""
    from reproduction import report

    paper = report.build(report.select_runs(Store(PAPER_SIZE), full=True))
    assert "paper_alpha_energy_full" in [r.ref.split("/")[0] for r in paper.runs]
    judged = {c.paper for c in paper.claims if c.verdict != NO_DATA}
    for statement in ("alpha ~ 2 (ballistic) for E < 0.35", "alpha ~ 1 (diffusion) for E > 0.7",
                      "D linear in E with slope 0.32 in the alpha = 1 regime",
                      "alpha = 3 - nu (1 < nu < 2) near the loss of integrability (0.4 < E < 0.5 here)"):
        assert statement in judged, statement
    ballistic = next(c for c in paper.claims if c.paper == "alpha ~ 2 (ballistic) for E < 0.35")
    assert ballistic.verdict == AGREES  # regular orbits at low energy turn at a constant rate over 1e7
    cmd = [sys.executable, "-m", "engine.cli", "report", "--store", str(report_store.root), "--paper-size",
           str(PAPER_SIZE), "--out", str(tmp_path / "r.html")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    shipped = done.stdout.split("Runs, paper size:")[1]
    assert "`paper_alpha_energy_full/" in shipped and "T 1e+07" in shipped
    assert "run with --set" not in done.stdout.split("Runs, paper size:")[1] and "cut down" not in done.stderr
