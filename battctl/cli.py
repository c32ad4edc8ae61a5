"""The ``battctl`` command line: ``battctl demo``, ``bench``, ``info``, ``study`` and ``reproduce``."""
from __future__ import annotations

import argparse
import sys
from typing import Optional


def _cmd_demo(args: argparse.Namespace) -> int:
    from . import demo

    return demo.run()


def _cmd_bench(args: argparse.Namespace) -> int:
    from .bench import main as bench_main

    return bench_main(args.rest, prog="battctl bench")


def _cmd_info(args: argparse.Namespace) -> int:
    import numpy

    from . import __version__, ida_check
    from ._threads import get_num_threads

    print(f"battctl {__version__}")
    print(f"SUNDIALS major version: {ida_check.sundials_major()}; KLU: {ida_check.have_klu()}")
    print(f"NumPy {numpy.__version__}; kernel threads: {get_num_threads()} (BATTCTL_NUM_THREADS)")
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from pathlib import Path

    if args.name == "ch4":
        from .switching import study

        res = study.run(quick=not args.full, out=None if args.out is None else Path(args.out),
                        progress=not args.no_progress)
        print(res.report())
        if args.out is not None:
            print(f"written to {args.out}")
        return 0
    from .phev import health_study

    res = health_study.run(quick=not args.full, healths=tuple(args.health), directory=args.directory,
                           executor="serial" if args.serial else "process", progress=not args.no_progress)
    text = res.report()
    print(text)
    if args.out is not None:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        for h, ps in res.sets.items():
            ps.save(out / f"pareto_{h}.nc")
        if res.table is not None:
            res.table.data.to_csv(out / "table_3_2.csv")
        (out / "report.txt").write_text(text + "\n")
        print(f"written to {out}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    res = reproduce(args.out, quick=not args.full, executor="serial" if args.serial else "process", dask=args.dask,
                    progress=not args.no_progress)
    print(f"{len(res.computed())} nodes computed, {len(res.loaded())} loaded, {res.wall_s:.1f} s; "
          f"report: {args.out}/report/index.html (and index.md); log: {args.out}/run_log.json")
    if args.gallery is not None:
        from pathlib import Path

        from .reproduce.gallery import write_gallery

        print(f"gallery: {write_gallery(Path(args.out) / 'report', args.gallery)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``battctl`` console script."""
    ap = argparse.ArgumentParser(prog="battctl", description="Battery-health-conscious power management "
                                 "(DFN + SEI on SUNDIALS, reduced models, SDP/DDP in C).")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("demo", help="run every capability on the built-in defaults and print what it did")
    p.set_defaults(func=_cmd_demo)
    p = sub.add_parser("bench", help="time the C kernels against reference implementations "
                       "(`battctl bench -h`: the runner's options)", add_help=False)
    p.add_argument("rest", nargs=argparse.REMAINDER)
    p.set_defaults(func=_cmd_bench)
    p = sub.add_parser("info", help="print build and runtime information")
    p.set_defaults(func=_cmd_info)
    p = sub.add_parser("study", help="run a thesis study (pareto: Secs. 3.4-3.5, both Pareto sets and Table 3.2; "
                       "ch4: Chapter 4 explained, k_n sensitivity, N-cell packs)",
                       description="Run a thesis study; `battctl study NAME -h` lists its options.")
    studies = p.add_subparsers(dest="name", metavar="NAME", required=True)
    for name, text, full in (
            ("pareto", "Secs. 3.4-3.5: both Pareto sets and Table 3.2", " (about an hour on 2 cores)"),
            ("ch4", "Chapter 4 explained, k_n sensitivity, N-cell packs", "")):
        q = studies.add_parser(name, help=text, description=text + ".")
        mode = q.add_mutually_exclusive_group()
        mode.add_argument("--quick", action="store_true", help="coarse sizes (default; pareto: a few minutes, "
                          "ch4: about a minute)")
        mode.add_argument("--full", action="store_true", help=f"the thesis's sizes{full}")
        if name == "pareto":
            q.add_argument("--health", nargs="+", choices=["film", "ah"], default=["film", "ah"],
                           help="which Pareto sets")
            q.add_argument("--directory", default=None, help="checkpoint folder (a repeated run resumes from it)")
            q.add_argument("--serial", action="store_true",
                           help="run the points in this process (C threads) instead of a pool")
        q.add_argument("--out", default=None, help="folder for the report and the study's data (pareto: the "
                       "datasets and Table 3.2 as CSV; ch4: results.json and the figure)")
        q.add_argument("--no-progress", action="store_true",
                       help="no progress bars (BATTCTL_PROGRESS=0 hides them everywhere)")
        q.set_defaults(func=_cmd_study)
    p = sub.add_parser("reproduce", help="run every thesis study as a cached DAG and write a report beside the "
                       "thesis's values", description="Run every thesis study (Chapters 2-4) as nodes of a DAG "
                       "whose artefacts are cached by content hash (a re-run recomputes only what changed; a killed "
                       "run resumes), then write OUT/report/index.html and index.md.")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="coarse sizes, a few minutes on 2 cores (default)")
    mode.add_argument("--full", action="store_true", help="the thesis's sizes")
    p.add_argument("--out", default="reproduce_out", help="output folder: cache/, run_log.json, report/ "
                   "(default ./reproduce_out)")
    ex = p.add_mutually_exclusive_group()
    ex.add_argument("--serial", action="store_true", help="run the nodes one after the other in this process")
    ex.add_argument("--dask", default=None, metavar="ADDR", help="submit the nodes to a Dask scheduler "
                    "(tcp://host:port)")
    p.add_argument("--gallery", default=None, metavar="DIR", help="then copy the README gallery's figures "
                   "(battctl.reproduce.gallery.GALLERY) and their MANIFEST.json into DIR (the repository's: "
                   "docs/gallery)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar (BATTCTL_PROGRESS=0 hides them everywhere)")
    p.set_defaults(func=_cmd_reproduce)
    return ap


def main(argv: Optional[list[str]] = None) -> int:
    """Entry point of the ``battctl`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["bench"]:
        # the runner has its own parser (`battctl bench -h` is its help); argparse's REMAINDER would
        # refuse a first argument that looks like an option
        from .bench import main as bench_main

        return int(bench_main(argv[1:], prog="battctl bench") or 0)
    ap = build_parser()
    args = ap.parse_args(argv)
    if not getattr(args, "func", None):
        ap.print_help()
        return 2
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
