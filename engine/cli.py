"""The ``threebody`` command: run, list, show, dashboard, report, bench.

Every user error (a bad study file, an unknown run, an unavailable arch) ends with one line on stderr
and exit status 2, never a traceback.  ``run`` prints the run directory as the last line of stdout.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

from .errors import StoreError

EPILOG = """examples:
  threebody run studies/smoke.toml              # run a study, results in ./results
  threebody run studies/smoke.toml --resume     # continue the latest unfinished run of it
  threebody run studies/smoke.toml --workers 2  # on a local Dask cluster of 2 processes
  threebody run studies/smoke.toml --set integrate.dt=0.005   # change any key of the study
  threebody list                                # the catalogue of runs
  threebody show smoke                          # summary table of the latest smoke run
  threebody dashboard                           # browse the results on http://127.0.0.1:8050
  threebody report --out report.html            # the paper's claims beside the stored paper_* runs
  threebody bench --end-to-end                  # whole studies against the kernel alone, 1e4..1e6 cells
"""


MAX_BENCH_SIZE = 10**7
"""Largest ensemble ``bench`` times: its NumPy peer holds a dozen (N, 3, 2) arrays, and 1e7 takes minutes."""


def _sizes(text: str) -> list[int]:
    """``--sizes``: comma-separated ensemble sizes, each a whole number in [1, MAX_BENCH_SIZE]."""
    try:
        sizes = [int(s) for s in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, e.g. 1000,10000; got {text!r}") from None
    if not sizes or min(sizes) < 1 or max(sizes) > MAX_BENCH_SIZE:
        raise argparse.ArgumentTypeError(f"sizes must lie in [1, {MAX_BENCH_SIZE:.0e}]; got {text!r}")
    return sizes


def _store_path(text: str) -> str:
    """``--store``: a directory path (not empty: that would be the current folder)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("the store path is empty; name a directory (default ./results)")
    return text


def _choices(text: str, allowed: tuple[str, ...]) -> list[str]:
    """A comma-separated list of names, each one of ``allowed``."""
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names or any(n not in allowed for n in names):
        raise argparse.ArgumentTypeError(f"expected some of {', '.join(allowed)}, comma-separated; got {text!r}")
    return names


def _bounded(lo: int, hi: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number; got {text!r}") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(f"must be between {lo} and {hi}; got {value}")
        return value
    return parse


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``threebody: error: argument --port: ...`` and where to read more."""

    def error(self, message):
        self.exit(2, f"threebody: error: {message} (see: {self.prog} --help)\n")


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    ap = _Parser(prog="threebody", description="Ensembles of the harmonic three-body system: "
                                 "rotational random walks at zero angular momentum.", epilog=EPILOG,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--version", action="version", version=f"threebody {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def store_arg(p):
        p.add_argument("--store", default="results", type=_store_path, metavar="DIR",
                       help="results store directory (default ./results)")

    r = sub.add_parser("run", help="run (or resume) a study file", description="Run a study file: integrate every "
                       "initial condition and its replicas, compute the statistics on the fly, store the tables.")
    r.add_argument("study", metavar="STUDY.toml", help="study file (see docs/study-format.md)")
    store_arg(r)
    r.add_argument("--arch", choices=["cpu", "cuda", "vulkan", "auto"], help="override [integrate] arch")
    r.add_argument("--precision", choices=["f64", "f32"], help="override [integrate] precision")
    r.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", dest="overrides",
                   help="override any study key, e.g. --set integrate.dt=0.005 --set integrate.integrator=verlet "
                        "(repeatable; the value is TOML; the stored study.toml records the overrides)")
    ex = r.add_mutually_exclusive_group()
    ex.add_argument("--workers", type=_bounded(1, 4096), metavar="N",
                    help="run chunks on a local Dask cluster of N processes")
    ex.add_argument("--scheduler", metavar="ADDRESS", help="run chunks on an existing Dask cluster (tcp://host:port)")
    r.add_argument("--resume", action="store_true", help="continue the latest unfinished run of this exact study")
    r.add_argument("--label", metavar="TEXT", help="a short name for the run (at most 80 characters), shown by "
                   "list, on the dashboard's Runs page and as its legend text")
    r.add_argument("--quiet", action="store_true", help="no progress bar")

    lst = sub.add_parser("list", help="list the runs in the store", description="List the catalogue of runs.")
    store_arg(lst)

    s = sub.add_parser("show", help="print a run's summary table",
                       description="Print the summary table of a run: STUDY (its latest run), STUDY/RUN_ID or RUN_ID.")
    s.add_argument("run", metavar="RUN", help="STUDY, STUDY/RUN_ID or RUN_ID")
    store_arg(s)
    s.add_argument("--table", default="summary", help="which table (summary, trajectories, msd, bouts, series)")
    s.add_argument("--all-columns", action="store_true", help="print every column")
    s.add_argument("--format", choices=("text", "csv", "json"), default="text",
                   help="text (default: a header and the main columns), or csv / json (records) with every column")
    s.add_argument("--out", metavar="FILE", help="write to FILE instead of standard output")

    d = sub.add_parser("dashboard", help="open the Dash dashboard on the store",
                       description="Serve the dashboard on the store, with a worker beside it that runs the "
                       "requests made from the page (engine.service).")
    store_arg(d)
    d.add_argument("--host", default="127.0.0.1", help="interface to listen on (default 127.0.0.1)")
    d.add_argument("--port", type=_bounded(1, 65535), default=8050, help="port (default 8050)")
    d.add_argument("--no-worker", action="store_true", help="start no worker: requests wait for `threebody serve`")
    d.add_argument("--scheduler", metavar="ADDRESS", help="the worker runs each request on this Dask cluster "
                   "(tcp://host:port) instead of in its own process")

    sv = sub.add_parser("serve", help="run the requests queued in the store (the dashboard's worker)",
                        description="Run the store's requests one at a time in this process, Taichi kept "
                        "initialised (engine.service), until Ctrl-C or SIGTERM (a running request is saved "
                        "and resumed by the next worker).")
    store_arg(sv)
    sv.add_argument("--once", action="store_true", help="stop when the queue is empty")
    sv.add_argument("--scheduler", metavar="ADDRESS", help="run each request on this Dask cluster (tcp://host:port) "
                    "instead of in this process")

    sb = sub.add_parser("submit", help="queue a study file as a request for the worker",
                        description="Validate a study file and queue it in the store for `threebody serve` (or "
                        "the dashboard's worker); prints the request id.  Limits: engine.requests.")
    sb.add_argument("study", metavar="STUDY.toml")
    store_arg(sb)
    sb.add_argument("--label", help="the run's label (default: the study name)")

    rp = sub.add_parser("report", help="HTML report: the paper's claims beside our numbers",
                        description="Evaluate the paper's claims on stored runs of studies/paper_*.toml and write a "
                        "self-contained HTML report (and optionally the claims table as Markdown).  RUN is "
                        "STUDY/RUN_ID (one run) or STUDY (its completed runs); none: every completed CPU-size "
                        "paper run in the store.")
    rp.add_argument("runs", nargs="*", metavar="RUN", help="runs to use (default: all paper_* runs in the store)")
    store_arg(rp)
    rp.add_argument("--full", action="store_true", help="without RUN: use the paper-size *_full studies")
    rp.add_argument("--out", default="report.html", metavar="FILE", help="HTML file to write (default report.html)")
    rp.add_argument("--markdown", metavar="FILE", help="also write the claims table as Markdown (replaces the "
                    "block between <!-- report:begin --> and <!-- report:end --> if FILE has one)")
    rp.add_argument("--paper-size", metavar="STORE", help="a store of paper-size (*_full) runs whose claims go beside "
                    "the CPU-size ones (made with SIZE=full bash scripts/reproduce.sh STORE)")

    b = sub.add_parser("bench", help="throughput benchmark against NumPy and Numba peers",
                       description="Time the engine and its peers on the same initial conditions and steps.")
    b.add_argument("--sizes", type=_sizes,
                   help="comma-separated ensemble sizes N (default 1000,10000,100000; --quick: 1000,10000)")
    b.add_argument("--steps", type=_bounded(1, 10**9), default=2000,
                   help="steps per timing, at least (small N run more: 2e7 triangle-steps per launch)")
    b.add_argument("--repeat", type=_bounded(1, 1000), default=3, help="repetitions (median reported)")
    b.add_argument("--quick", action="store_true", help="a small, fast subset: Euler only, 1000 steps, 2 repeats")
    b.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    b.add_argument("--end-to-end", action="store_true",
                   help="time whole studies (plan, integration, checkpoints, fits, store) beside the kernel alone "
                        "(default sizes 1e4,1e5,1e6)")
    b.add_argument("--keep", metavar="DIR", help="--end-to-end: keep the runs in this store")
    b.add_argument("--msd-requests", type=lambda text: _choices(text, ("map", "paper")),
                   help="--end-to-end: what the map asks of the MSD, comma-separated (default map,paper: the MSD "
                        "alone, then every moment and row)")
    return ap


def without_numpy_hugepages() -> None:
    """Turn off NumPy's advice that the kernel back its large arrays with transparent huge pages, in the
    process ``threebody`` owns, unless ``NUMPY_MADVISE_HUGEPAGE`` says what to do (:func:`main` then sets
    the variable to 0 for the processes it starts, which read it when they import NumPy).

    Where the kernel's THP defrag setting is ``madvise`` (a common default), that advice makes the first
    touch of fresh memory wait for the kernel to compact memory into huge pages: on the project's 2-core
    VM a first 160 MB array took 0.02-1.8 s with it (0.07 s without), and a 10^6-cell map's plan, fits and
    store 9.5-11.4 s with it against 7.7-9.3 s without, five interleaved runs each (benchmarks/hugepages.py;
    benchmarks/RESULTS.md, "Transparent huge pages").  It changes no number, only when memory is ready."""
    if "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        return
    try:
        from numpy._core import multiarray
    except ImportError:  # NumPy 1.x
        from numpy.core import multiarray
    getattr(multiarray, "_set_madvise_hugepage", lambda enabled: None)(False)


def main(argv=None) -> int:
    os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")  # no banner on stdout (Dask workers inherit it)
    without_numpy_hugepages()
    os.environ.setdefault("NUMPY_MADVISE_HUGEPAGE", "0")  # and the processes it starts (a local Dask cluster's workers)
    args = _parser().parse_args(argv)
    from .errors import BackendError, RunError, StoreError, StudyError

    try:
        return {"run": cmd_run, "list": cmd_list, "show": cmd_show, "dashboard": cmd_dashboard,
                "report": cmd_report, "bench": cmd_bench, "serve": cmd_serve, "submit": cmd_submit}[args.command](args)
    except (StudyError, StoreError, BackendError, RunError) as e:
        print(f"threebody: error: {e}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `threebody show ... | head`: the reader left; nothing to say
        _quiet_stdout()
        return 0
    except OSError as e:  # a store on a full or read-only disk, a path that is a file, a port in use
        path = e.filename or getattr(args, "store", None)
        where = f" ({'the store ' if not e.filename else ''}{path})" if path else ""
        print(f"threebody: error: {e.strerror or e}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("threebody: interrupted", file=sys.stderr)
        return 130


def _quiet_stdout() -> None:
    """After a broken pipe, point stdout at /dev/null so that the interpreter's final flush is silent."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())


def cmd_run(args) -> int:
    from . import runner, study as study_mod
    from .store import Store

    overrides = list(args.overrides) + [f'integrate.{k}="{getattr(args, k)}"' for k in ("arch", "precision")
                                        if getattr(args, k)]
    if args.label is not None and (len(args.label) > 80 or any(ord(c) < 32 for c in args.label)):
        raise study_mod.StudyError(f"--label: at most 80 characters and no control characters; got {args.label!r}")
    st = study_mod.load(args.study, overrides)
    text = study_mod.read_text(args.study)
    if overrides:
        text = "".join(f"# run with --set {o}\n" for o in overrides) + text
    try:
        path = runner.run(st, Store(args.store), source=args.study, study_text=text, resume=args.resume, label=args.label,
                          overrides=overrides,
                          workers=args.workers, scheduler=args.scheduler, progress=not args.quiet)
    except runner.Interrupted:
        print(f"threebody: interrupted after saving; resume with: {_resume_command(args)}", file=sys.stderr)
        return 130
    except study_mod.StudyError:
        raise  # already names the file
    except ValueError as e:  # a value only the engine could check (for example an observer window)
        raise study_mod.StudyError(f"{args.study}: {e}") from None
    _print_summary(Store(args.store), st.study.name, path.name, brief=True)
    print(path)
    return 0


def _resume_command(args) -> str:
    """The command that continues this run: the same study file, store and overrides, plus --resume."""
    import shlex

    parts = ["threebody", "run", args.study, "--store", args.store]
    parts += [x for o in args.overrides for x in ("--set", o)]
    parts += [x for k in ("arch", "precision") if getattr(args, k) for x in (f"--{k}", getattr(args, k))]
    return shlex.join(parts + ["--resume"])


def cmd_list(args) -> int:
    from .store import Store

    if not Path(args.store).is_dir():
        raise StoreError(f"no store at {args.store} (not a directory){': run a study first (threebody run studies/smoke.toml)' if not Path(args.store).exists() else ''}")
    cat = Store(args.store).catalogue()
    if cat.empty:
        print(f"no runs in {args.store}")
        return 0
    cat["progress"] = (100 * cat["progress"].astype(float)).round(1).astype(str) + "%"
    cat["size"] = (cat.pop("size_bytes") / 1e6).round(2).astype(str) + " MB"
    cat["wall_s"] = cat.wall_s.astype(float).round(1)
    cat["description"] = cat.description.map(lambda d: d if not isinstance(d, str) or len(d) <= 40 else d[:39] + "…")
    for column in ("study", "label", "description", "overrides", "error", "owner"):
        cat[column] = cat[column].map(printable)
    optional = lambda *names: [c for c in names if cat[c].notna().any()]  # noqa: E731
    columns = (["study", "run_id"] + optional("label") +
               ["status", "progress", "n_groups", "replicas", "dt", "duration", "arch", "precision", "started", "wall_s",
                "size", "tables"] + optional("overrides", "description", "error"))
    print(cat[columns].fillna("").to_string(index=False))
    return 0


def printable(text):
    """A stored string made safe for a terminal: control characters (escape sequences, carriage
    returns, a manifest's hand-edited bytes) shown as \\xNN instead of acting on the terminal."""
    if not isinstance(text, str):
        return text
    return "".join(c if c.isprintable() else f"\\x{ord(c):02x}" if ord(c) < 256 else f"\\u{ord(c):04x}" for c in text)


SHOW_COLUMNS = ["group", "energy", "alpha", "alpha_lo", "alpha_hi", "alpha_sys", "K_alpha", "D", "D_lo", "D_hi", "nu",
                "nu_lo", "nu_hi", "nu_gof_p", "lyapunov", "swim_alpha", "swim_alpha_lo", "swim_alpha_hi", "swim_D",
                "swim_speed", "n_trajectories", "n_excluded"]


def _print_summary(store, study: str, run_id: str, brief: bool = False, all_columns: bool = False,
                   table: str = "summary") -> None:
    import pandas as pd

    columns, path = None, store.table_path(study, run_id, table)
    if table == "summary" and not all_columns and path.exists():  # only the columns shown are read (a 1e6-row
        from .store import read_schema_names                        # summary: 0.5 GB less at the run's end)

        names = set(read_schema_names(path))
        columns = [c for c in SHOW_COLUMNS if c in names]
    limit = 40 if brief else 10_000
    if brief and path.exists():  # the rows shown only: a 10^6-row summary is not read whole to print ten
        from .store import read_parquet_ends

        df, n = read_parquet_ends(path, columns, rows=limit // 2)  # a table of up to 40 rows comes whole
        if n > limit:
            df = pd.concat([df.iloc[:5], df.iloc[-5:]])
    else:
        df = store.read_table(study, run_id, table, columns)
        n = len(df)
    with pd.option_context("display.max_rows", limit, "display.width", 160,
                           "display.max_columns", None, "display.float_format", "{:.4g}".format):
        print(f"{study}/{run_id} {table}:")
        if n <= limit and len(df) == n:
            print(df.to_string(index=False))
        elif len(df) < n:  # the first and last five rows, as pandas shows a long frame
            lines = df.to_string().splitlines()
            print("\n".join(lines[:6] + ["..."] + lines[6:]) + f"\n\n[{n} rows x {df.shape[1]} columns]")
        else:
            print(df)


def cmd_show(args) -> int:
    from .store import Store

    store = Store(args.store)
    study, run_id = store.find_run(args.run)
    if args.format != "text":
        df = store.read_table(study, run_id, args.table)
        text = df.to_csv(index=False) if args.format == "csv" else df.to_json(orient="records", double_precision=15) + "\n"
    else:
        m = store.manifest(study, run_id)
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            print(f"status {m.status}, {m.n_groups} groups, {m.n_trajectories} trajectories, arch {m.arch}, "
                  f"{m.precision}, {m.integrator}, dt {m.dt}, duration {m.duration}")
            _print_summary(store, study, run_id, all_columns=args.all_columns, table=args.table)
        text, df = buffer.getvalue(), None
    if not args.out:
        sys.stdout.write(text)
        return 0
    try:
        Path(args.out).write_text(text)
    except OSError as e:
        raise StoreError(f"--out {args.out}: {e.strerror or e}") from None
    if df is not None:
        print(f"{study}/{run_id} {args.table}: {len(df)} rows written to {args.out}", file=sys.stderr)
    return 0


def cmd_dashboard(args) -> int:
    import socket

    from dashboard.app import serve

    try:  # the address is tried before the app starts, so a wrong one is one line, not a server that exits
        family = socket.getaddrinfo(args.host, args.port, type=socket.SOCK_STREAM)[0][0]
        with socket.socket(family, socket.SOCK_STREAM) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            probe.bind((args.host, args.port))
    except (OSError, UnicodeError) as e:
        raise StoreError(f"dashboard: cannot listen on {args.host}:{args.port} ({getattr(e, 'strerror', None) or e})") from None
    worker = None if args.no_worker else start_worker(args.store, args.scheduler)
    try:
        serve(args.store, host=args.host, port=args.port)
    finally:
        if worker is not None:
            stop_worker(worker)
    return 0


def start_worker(store, scheduler: str | None = None) -> subprocess.Popen:
    """``threebody serve STORE [--scheduler ADDRESS]`` as a child process (the dashboard's own process never
    imports Taichi)."""
    Path(store).mkdir(parents=True, exist_ok=True)
    extra = ["--scheduler", scheduler] if scheduler else []
    return subprocess.Popen([sys.executable, "-m", "engine.cli", "serve", "--store", str(store), *extra])


def stop_worker(worker) -> None:
    """SIGTERM (a running request is saved and requeued), then wait; killed after 60 s."""
    worker.terminate()
    try:
        worker.wait(60)
    except subprocess.TimeoutExpired:
        worker.kill()


def cmd_serve(args) -> int:
    from .service import serve

    return serve(args.store, once=args.once, scheduler=args.scheduler)


def cmd_submit(args) -> int:
    from . import requests, study as study_mod

    study_mod.load(args.study)  # the file's own one-line errors first
    request = requests.submit(args.store, study_mod.read_text(args.study), label=args.label or "",
                              origin=f"cli: {args.study}")
    print(request.id)
    return 0


def cmd_report(args) -> int:
    from reproduction.report import main as report_main

    return report_main(args)


def cmd_bench(args) -> int:
    if args.end_to_end:
        from benchmarks.end_to_end import main as end_to_end_main

        return end_to_end_main(args)
    from benchmarks.throughput import main as bench_main

    return bench_main(args)


if __name__ == "__main__":
    sys.exit(main())
