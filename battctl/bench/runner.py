"""Timing machinery of the benchmark runner (see :mod:`battctl.bench`)."""
from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import statistics
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from .header import collect, lines, pinned

OURS = "<battctl>"  # battctl's side among the implementations timed together (no reference is named so)


@dataclass
class Case:
    """One benchmark: our implementation against references on the same inputs.

    Parameters
    ----------
    name : str
        Short identifier used on the command line.
    description : str
        One line saying what is timed.
    setup : callable
        ``setup() -> dict`` builds the inputs (not timed).
    ours : callable
        ``ours(inputs) -> result``: battctl's implementation.
    references : dict of str to callable
        ``ref(inputs) -> result`` for each reference.
    check : callable, optional
        ``check(our_result, {name: ref_result}) -> str``: agreement summary to print.
    target : str
        The target the issue sets, printed beside the ratios.
    repeats : int
        Timed repeats per implementation (after one warm-up run).
    ref_repeats : int, optional
        Timed repeats of the references (default: ``repeats``).
    ref_warmup : bool
        Warm the references up first; turn off for references that take minutes, whose
        first run is then timed too (it has no JIT or cache to warm).
    ref_notes : dict of str to str
        A note printed beside a reference's ratio and stored with it in --json, for references
        whose ratio is not one of equal problems (``"different cell"``).
    run : callable, optional
        ``run(case, repeats, threads, out) -> dict``: a case that is not one timing of ``ours``
        against its references (a sweep) times and prints itself; ``setup``, ``ours`` and
        ``references`` are then the sweep's own.
    """

    name: str
    description: str
    setup: Callable[[], dict]
    ours: Callable[[dict], Any]
    references: dict = field(default_factory=dict)
    check: Optional[Callable[[Any, dict], str]] = None
    target: str = ""
    repeats: int = 5
    ref_repeats: Optional[int] = None
    ref_warmup: bool = True
    ref_notes: dict = field(default_factory=dict)
    run: Optional[Callable[..., dict]] = None


def discover() -> dict[str, Case]:
    """All cases of the modules ``battctl.bench.case_*``, by name."""
    from battctl import bench as pkg

    cases: dict[str, Case] = {}
    for mod in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if mod.name.startswith("case_"):
            module = importlib.import_module(f"battctl.bench.{mod.name}")
            for case in getattr(module, "CASES", []):
                cases[case.name] = case
    return cases


def time_calls(fn: Callable[[dict], Any], inputs: dict, repeats: int, warmup: bool = True,
               threads: int = 1) -> tuple[float, list[float], Any]:
    """Median time of ``fn(inputs)`` over ``repeats`` calls, each with the thread pools pinned.

    Parameters
    ----------
    fn : callable
        The implementation to time.
    inputs : dict
        Its argument (from the case's set-up).
    repeats : int
        Timed calls.
    warmup : bool
        Call once untimed first (its result is the one returned).
    threads : int
        BLAS/OpenMP pool limit in force during every call (:func:`battctl.bench.header.pinned`).

    Returns
    -------
    (float, list of float, object)
        Median [s], all times [s], and the first call's result.
    """
    timed = time_interleaved({"fn": fn}, inputs, {"fn": repeats}, {"fn": warmup}, threads)["fn"]
    if isinstance(timed, ImportError):
        raise timed
    return timed


def time_interleaved(fns: dict[str, Callable[[dict], Any]], inputs: dict, repeats: dict[str, int],
                     warmup: Optional[dict[str, bool]] = None, threads: int = 1) -> dict[str, Any]:
    """Time several implementations on the same inputs, their calls in alternation.

    On a machine whose speed drifts from minute to minute (the other tenants of a VM), timing one
    implementation's calls in a block and then the other's lets a slow minute fall on one side
    only, and the ratio moves with it.  Here the calls alternate: each round times every
    implementation due in it, in an order that turns from one such round to the next, and an
    implementation with fewer repeats than the most is spread evenly over the rounds.

    Parameters
    ----------
    fns : dict of str to callable
        ``fn(inputs) -> result`` by name.
    inputs : dict
        Their argument.
    repeats : dict of str to int
        Timed calls of each (at least 1).
    warmup : dict of str to bool, optional
        Call untimed first (default: all of them).
    threads : int
        BLAS/OpenMP pool limit in force during every call (:func:`battctl.bench.header.pinned`).

    Returns
    -------
    dict
        By name: ``(median [s], all times [s], first result)``, or the :class:`ImportError` with
        which that implementation failed (the others go on without it).
    """
    warmup = {} if warmup is None else warmup
    out: dict[str, Any] = {}
    first: dict[str, Any] = {}
    for name, fn in fns.items():
        if warmup.get(name, True):
            try:
                with pinned(threads):
                    first[name] = fn(inputs)  # warm-up (and the result to check)
            except ImportError as exc:
                out[name] = exc
    live = [name for name in fns if name not in out]
    rounds = max([repeats[name] for name in live] or [0])
    due = {name: {(j * rounds) // repeats[name] for j in range(repeats[name])} for name in live}
    times: dict[str, list[float]] = {name: [] for name in live}
    turn = 0  # rounds so far with more than one call: the order turns with each of them
    for r in range(rounds):
        now = [name for name in live if r in due[name]]
        now = now[turn % len(now):] + now[:turn % len(now)]
        turn += len(now) > 1
        for name in now:
            if name in out:
                continue
            try:
                with pinned(threads):  # per call: pools a reference loaded on its first call are limited too
                    t0 = time.perf_counter()
                    res = fns[name](inputs)
                    times[name].append(time.perf_counter() - t0)
            except ImportError as exc:  # a reference not warmed up fails on its first timed call
                out[name] = exc
                continue
            first.setdefault(name, res)
    for name in live:
        if name not in out:
            out[name] = (statistics.median(times[name]), times[name], first[name])
    return out


def fmt_time(seconds: float) -> str:
    """A duration in the runner's fixed-width style (s, ms or us)."""
    if seconds >= 1:
        return f"{seconds:8.3f} s "
    if seconds >= 1e-3:
        return f"{seconds * 1e3:8.3f} ms"
    return f"{seconds * 1e6:8.1f} us"


def _scaled(case: Case, inputs: dict, n: int, med: float, nthreads: int, out, row: dict) -> None:
    """Time battctl again with ``nthreads`` kernel threads (pools pinned to as many) and print the speed-up."""
    from battctl import set_num_threads

    old = set_num_threads(nthreads)
    try:
        smed, stimes, _ = time_calls(case.ours, inputs, n, threads=nthreads)
    finally:
        set_num_threads(old)
    speedup = med / smed if smed > 0 else float("inf")
    print(f"  {f'battctl on {nthreads} threads':<34s} median {fmt_time(smed)}   speed-up {speedup:5.2f}x  (n={n})",
          file=out)
    row["scaling"] = {"threads": nthreads, "median_s": smed, "times_s": stimes, "speedup": speedup}


def run_case(case: Case, repeats: Optional[int] = None, out=None, threads: Optional[int] = None,
             scaling: Optional[int] = None) -> dict:
    """Time one case and print its rows.

    Parameters
    ----------
    case : Case
        The case.
    repeats : int, optional
        Timed repeats (default: the case's own).
    out : file, optional
        Where the rows go (default: ``sys.stdout``).
    threads : int, optional
        Pool limit of every timed call (default: battctl's kernel thread count).
    scaling : int, optional
        Also time battctl with this many kernel threads and print the speed-up over ``threads``
        (not for self-timing cases).

    Returns
    -------
    dict
        Medians, times, ratios, the pool limit and the agreement line.
    """
    out = sys.stdout if out is None else out  # looked up per call (a default would bind it at import)
    if threads is None:
        from battctl import get_num_threads

        threads = get_num_threads()
    if case.run is not None:
        return case.run(case, repeats, threads, out)
    inputs = case.setup()
    n = repeats or case.repeats
    rn = case.ref_repeats or n
    print(f"\n[{case.name}] {case.description}", file=out)
    if case.target:
        print(f"  target: {case.target}", file=out)
    timed = time_interleaved({OURS: case.ours, **case.references}, inputs,
                             {OURS: n, **{name: rn for name in case.references}},
                             {OURS: True, **{name: case.ref_warmup for name in case.references}}, threads)
    if isinstance(timed[OURS], ImportError):
        raise timed[OURS]
    med, times, ours_res = timed[OURS]
    row = {"case": case.name, "description": case.description, "target": case.target, "threads": threads,
           "ours_median_s": med, "ours_times_s": times, "references": {}}
    print(f"  {'battctl':<34s} median {fmt_time(med)}   (n={n})", file=out)
    if scaling is not None and scaling != threads:
        _scaled(case, inputs, n, med, scaling, out, row)
    ref_results = {}
    for rname in case.references:
        if isinstance(timed[rname], ImportError):
            print(f"  {rname:<34s} skipped: {timed[rname]}", file=out)
            row["references"][rname] = {"skipped": str(timed[rname])}
            continue
        rmed, rtimes, rres = timed[rname]
        ref_results[rname] = rres
        ratio = rmed / med if med > 0 else float("inf")
        note = case.ref_notes.get(rname, "")
        print(f"  {rname:<34s} median {fmt_time(rmed)}   ratio {ratio:8.1f}x  (n={rn})"
              + (f"  [{note}]" if note else ""), file=out)
        row["references"][rname] = {"median_s": rmed, "times_s": rtimes, "ratio": ratio}
        if note:
            row["references"][rname]["note"] = note
    if case.check is not None:
        summary = case.check(ours_res, ref_results)
        print(f"  agreement: {summary}", file=out)
        row["agreement"] = summary
    return row


def main(argv: Optional[list[str]] = None, prog: str = "python -m battctl.bench") -> int:
    """Command-line entry point of the benchmark runner (``prog``: the name its usage line shows)."""
    cases = discover()
    ap = argparse.ArgumentParser(prog=prog,
                                 description="Time battctl kernels against reference implementations.")
    ap.add_argument("cases", nargs="*", metavar="CASE", help=f"cases to run (default: all): {', '.join(cases)}")
    ap.add_argument("--repeats", type=int, default=None, help="timed repeats per implementation")
    ap.add_argument("--threads", type=int, default=1, help="threads inside battctl kernels and in the references' BLAS/OpenMP pools "
                    "(default 1: one core)")
    ap.add_argument("--scaling", type=int, default=None, metavar="N",
                    help="also time battctl on N kernel threads and print its speed-up over --threads")
    ap.add_argument("--json", metavar="FILE", help="also write the results as JSON")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    args = ap.parse_args(argv)
    if args.list:
        for c in cases.values():
            print(f"{c.name:<24s} {c.description}")
        return 0
    unknown = [c for c in args.cases if c not in cases]
    if unknown:
        ap.error(f"unknown case(s): {', '.join(unknown)}; known: {', '.join(cases)}")
    from battctl import set_num_threads

    set_num_threads(args.threads)
    head = collect(args.threads)
    print(f"battctl benchmark runner: {args.threads} thread(s); ratio = reference median / battctl median, "
          "the calls of both timed in alternation")
    for line in lines(head):
        print(f"  {line}")
    if args.scaling is not None and args.scaling < 1:
        ap.error(f"--scaling: expected a positive number of threads, got {args.scaling}")
    rows = [run_case(cases[name], args.repeats, threads=args.threads, scaling=args.scaling)
            for name in (args.cases or list(cases))]
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump({"header": head, "cases": rows}, fh, indent=1)
    return 0
