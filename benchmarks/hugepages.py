"""The host phases of a 10^6-cell map with NumPy's transparent-huge-page advice on and off, interleaved.

``threebody`` turns the advice off in its own process (engine.cli.without_numpy_hugepages) unless
``NUMPY_MADVISE_HUGEPAGE`` is set; this runs the end-to-end bench's map study (benchmarks/end_to_end.py,
the map request) cut to T = 40 as ``threebody run`` in fresh processes, with the variable at 1 and at 0
in turn, ``rounds`` times, and reports each run's phases from its manifest.  Usage::

    python -m benchmarks.hugepages [--cells 1000000] [--rounds 5] [--json FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.end_to_end import study_text


def one_run(study: Path, advice: str) -> dict:
    from engine.store import Store

    with tempfile.TemporaryDirectory() as store:
        env = {**os.environ, "NUMPY_MADVISE_HUGEPAGE": advice}
        subprocess.run([sys.executable, "-m", "engine.cli", "run", str(study), "--store", store, "--quiet",
                        "--set", "integrate.duration=40.0"], check=True, capture_output=True, env=env)
        s = Store(store)
        m = s.manifest(*s.find_run(study.stem))
    host = sum(m.phases[p] for p in ("plan", "fit", "store"))
    return {"advice": advice, "phases_s": {k: round(v, 2) for k, v in m.phases.items()}, "host_s": round(host, 2),
            "wall_s": round(m.wall_s, 1)}


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, default=1_000_000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", help="also write the results here")
    args = ap.parse_args(argv)
    runs = []
    with tempfile.TemporaryDirectory() as folder:
        study = Path(folder) / f"e2e_{args.cells}.toml"
        study.write_text(study_text(args.cells))
        for r in range(args.rounds):
            for advice in ("1", "0"):
                runs.append({"round": r + 1, **one_run(study, advice)})
                print(json.dumps(runs[-1]), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(runs, indent=1))
    return runs


if __name__ == "__main__":
    main()
