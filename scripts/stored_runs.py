"""Write the stored runs of tests/stored_runs: a small store as a release wrote it, which every later
release must still read (docs/store.md, "Runs outlive the code that made them").

    python scripts/stored_runs.py write   # once, by the release that made them (refuses to overwrite)

It holds three runs written by the release that made it (a normal-mode run with bouts, Lyapunov exponents
and a kept series; a 2-D map with Poincare sections; microcanonical atlas samples) and one hand-edited the
way an earlier release wrote it: ``schema_version`` and ``fits`` removed (schema 1), its study carrying a
key since removed from the schema (``observe.msd.max_lag_fraction``); its fit window is then read the way
schema-1 runs stored it (none of its own: [d/20, d/2] of its segment, the window it was fitted on).  tests/test_stored_runs.py opens all four on every
dashboard page and with ``list``, ``show`` and ``report``.
"""
from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
STORE = ROOT / "tests" / "stored_runs"

STUDIES = {
    "stored-tiny": {
        "study": {"name": "stored-tiny", "description": "stored runs: normal modes, bouts, Lyapunov, a kept series"},
        "initial": {"energy": [0.3, 0.6, 1.2], "replicas": 3, "seed": 2},
        "integrate": {"dt": 0.01, "duration": 600.0},
        "observe": {"msd": {"segment": 100.0}, "bouts": {}, "lyapunov": {},
                    "series": {"stride": 1.0, "groups": 1, "capacity": 64}},
        "run": {"n_boot": 20}},
    "stored-map": {
        "study": {"name": "stored-map", "description": "stored runs: a 3 x 2 map with Poincare sections"},
        "initial": {"replicas": 2, "seed": 4, "grid": [{"parameter": "energy", "values": [0.2, 0.7, 1.2]},
                                                       {"parameter": "phase_difference", "values": [0.4, 1.2]}]},
        "integrate": {"dt": 0.01, "duration": 300.0},
        "observe": {"msd": {"segment": 100.0}, "poincare": {"max_points": 2000}},
        "run": {"n_boot": 20}},
    "stored-atlas": {
        "study": {"name": "stored-atlas", "description": "stored runs: microcanonical samples for the atlas"},
        "initial": {"family": "microcanonical", "states_per_energy": 8, "replicas": 1, "seed": 4,
                    "grid": [{"parameter": "energy", "values": [0.2, 0.5, 1.2]}]},
        "integrate": {"dt": 0.02, "duration": 400.0},
        "observe": {"msd": {"segment": 100.0}, "lyapunov": {}, "poincare": {"max_points": 2000}},
        "run": {"n_boot": 20}},
}
EARLIER = "stored-earlier"
"""The study name of the run edited to look as a schema-1 release wrote it."""


def write() -> None:
    from engine import runner, study
    from engine.store import Store

    if STORE.exists():
        raise SystemExit(f"{STORE} exists: its runs are an earlier release's, kept for the tests; a release that changes "
                         "the layout adds its own runs beside them (copy them in by hand) instead of rewriting these")
    with tempfile.TemporaryDirectory() as tmp:
        store = Store(Path(tmp) / "store")
        paths = {name: runner.run(study.parse(raw), store, progress=False) for name, raw in STUDIES.items()}
        earlier = store.root / EARLIER / paths["stored-tiny"].name
        shutil.copytree(paths["stored-tiny"], earlier)
        manifest = json.loads((earlier / "manifest.json").read_text())
        for key in ("schema_version", "fits"):
            manifest.pop(key, None)
        manifest["study_name"] = manifest["study"]["study"]["name"] = EARLIER
        manifest["study"]["observe"]["msd"]["max_lag_fraction"] = 0.5  # a key the schema no longer has
        (earlier / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True))
        shutil.copytree(store.root, STORE)
    print(f"wrote {STORE}: {', '.join(sorted(p.parent.name + '/' + p.name for p in STORE.glob('*/*')))}")


if __name__ == "__main__":
    if sys.argv[1:] != ["write"]:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        sys.exit(2)
    write()
