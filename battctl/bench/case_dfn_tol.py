"""``dfn_tol``: the ``dfn_match`` problem at rtol 1e-4 .. 1e-8, speed and accuracy of both codes.

Both codes solve battctl's cell without SEI (1C for 3580 s from a full cell, x 20/20/20, r 20/20,
finite volumes everywhere) at rtol 1e-4, 1e-5, 1e-6, 1e-7 and 1e-8 with atol = rtol * 1e-2.  For
each rtol the case times battctl (its BDF) and PyBaMM's IDAKLU, and gives the RMS and maximum voltage
error of both against one tight solution: battctl's BDF at rtol 1e-10 / atol 1e-12 when it converges,
else battctl on IDA at the tightest of 1e-10, 1e-9, 1e-8 that does (:func:`tight_reference` says
which, and checks it against the tightest run of the other integrator).  PyBaMM's error against
battctl's reference includes the difference of the two implementations' discretisations, which no
tolerance removes: the line "reference vs PyBaMM at 1e-8" prints that floor, and PyBaMM's error
against its own rtol 1e-8 solution is printed beside it.

Whatever PyBaMM's IDAKLU writes to stderr is left visible: the case does not redirect it.  At rtol 1e-8
PyBaMM 26.12 prints "IDACalcIC ... linesearch algorithm failed" from its initialisation on its default
(Galerkin) particle discretisation, and returns a solution; on the finite-volume mesh used here it printed
nothing in our runs.
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np

from .case_dfn import MESH_PYBAMM, _dv, _pybamm, _rms_max_mV, _same_cell_sei, ours_match, setup_match
from .runner import OURS, Case, fmt_time, time_interleaved

RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
ATOL_PER_RTOL = 1e-2
# the tight solution: the first of these that converges; then the other integrator's first, as a check
TIGHT = (("bdf", 1e-10, 1e-12), ("ida", 1e-10, 1e-12), ("ida", 1e-9, 1e-11), ("ida", 1e-8, 1e-10))


def tight_reference(candidates: tuple = TIGHT) -> dict[str, Any]:
    """The tight solution of the ``dfn_match`` problem, and a check of it by the other integrator.

    Each candidate runs with ``fallback="raise"``, so a BDF failure is not silently repeated by IDA.

    Parameters
    ----------
    candidates : tuple of (str, float, float)
        (integrator, rtol, atol), in order of preference.

    Returns
    -------
    dict
        ``t``, ``V`` and ``label`` of the first candidate that converged, ``failed`` (the labels and
        errors of those before it), and ``check``: the RMS and max difference [mV] to the first
        converging candidate of the other integrator (``None`` if none converged).
    """
    from battctl.cell import DFN
    from battctl.cell.dfn import Simulator
    from battctl.errors import SolverError

    found: dict[str, dict] = {}
    failed = []
    for integrator, rtol, atol in candidates:
        if integrator in found:
            continue
        label = f"battctl {'BDF' if integrator == 'bdf' else 'IDA'} rtol {rtol:.0e} atol {atol:.0e}"
        sim = Simulator(DFN(sei=_same_cell_sei(), rtol=rtol, atol=atol, integrator=integrator, fallback="raise",
                            **MESH_PYBAMM))
        try:
            res = ours_match({"sim": sim, "setup_s": 0.0})
        except SolverError as exc:
            failed.append((label, str(exc).split(" -- ")[0]))
            continue
        found[integrator] = {**res, "label": label}
    if not found:
        raise SolverError(f"no tight solution of dfn_match converged: {failed}")
    ref = found.get("bdf") or found["ida"]
    other = found.get("ida") if ref is found.get("bdf") else None
    check = None if other is None else {"label": other["label"], **dict(zip(("rms_mV", "max_mV"),
                                                                          _rms_max_mV(_dv(other, ref))))}
    return {"t": ref["t"], "V": ref["V"], "label": ref["label"], "failed": failed, "check": check}


def _err(res: Optional[dict], ref: dict) -> tuple[float, float]:
    return (float("nan"), float("nan")) if res is None else _rms_max_mV(_dv(res, ref))


def _measure(case: Case, n: int, threads: int, ref: dict) -> tuple[list[dict], dict, Optional[str]]:
    """Time both codes at each rtol; errors against ``ref``.  Returns the rows, PyBaMM's runs, a skip reason."""
    sweep, pyb, skipped = [], {}, None
    for rtol in RTOLS:
        inp = setup_match(rtol, rtol * ATOL_PER_RTOL)
        fns = {OURS: case.ours} if skipped is not None else {OURS: case.ours, "pybamm": _pybamm("match")}
        timed = time_interleaved(fns, inp, {name: n for name in fns}, threads=threads)
        med, times, ours = timed[OURS]
        entry = {"rtol": rtol, "atol": rtol * ATOL_PER_RTOL, "ours_median_s": med, "ours_times_s": times}
        if isinstance(timed.get("pybamm"), ImportError):
            skipped = str(timed["pybamm"])
        elif "pybamm" in timed:
            pmed, ptimes, pyb[rtol] = timed["pybamm"]
            entry.update(pybamm_median_s=pmed, pybamm_times_s=ptimes, ratio=pmed / med,
                         pybamm_setup_s=pyb[rtol]["setup_s"])
        (entry["ours_rms_mV"], entry["ours_max_mV"]), (entry["pybamm_rms_mV"], entry["pybamm_max_mV"]) = \
            _err(ours, ref), _err(pyb.get(rtol), ref)
        sweep.append(entry)
    tightest = pyb.get(RTOLS[-1])
    for entry in sweep[:-1]:  # PyBaMM against its own tightest run: its tolerance error without the model difference
        entry["pybamm_vs_own_tightest_mV"] = None if tightest is None else _rms_max_mV(_dv(pyb[entry["rtol"]], tightest))
    sweep[-1]["pybamm_vs_own_tightest_mV"] = None
    return sweep, pyb, skipped


def _run(case: Case, repeats: Optional[int], threads: int, out) -> dict:
    """Time and print the sweep in the runner's style; the row for --json."""
    print(f"\n[{case.name}] {case.description}", file=out)
    print(f"  target: {case.target}", file=out)
    ref = tight_reference()
    fails = "".join(f"; {lab} failed ({err})" for lab, err in ref["failed"])
    chk = ref["check"]
    print(f"  reference: {ref['label']}{fails}" + ("" if chk is None else
          f"; vs {chk['label']}: RMS {chk['rms_mV']:.1e} mV, max {chk['max_mV']:.1e} mV"), file=out)
    sweep, pyb, skipped = _measure(case, repeats or case.repeats, threads, ref)
    print(f"  {'rtol':>6s} {'battctl':>11s} {'pybamm IDAKLU':>14s} {'ratio':>7s}  {'battctl vs ref':>19s}  "
          f"{'pybamm vs ref':>19s}  {'pybamm vs own 1e-8':>19s}   (errors RMS / max, mV)", file=out)
    for e in sweep:
        pcol = (f"{fmt_time(e['pybamm_median_s'])}  {e['ratio']:6.1f}x" if "ratio" in e else f"{'skipped':>14s} {'':>7s}")
        own = e["pybamm_vs_own_tightest_mV"]
        own = f"{'--':>19s}" if own is None else f"{own[0]:9.2e} / {own[1]:7.1e}"
        print(f"  {e['rtol']:6.0e} {fmt_time(e['ours_median_s'])} {pcol}  {e['ours_rms_mV']:9.2e} / {e['ours_max_mV']:7.1e}  "
              f"{e['pybamm_rms_mV']:9.2e} / {e['pybamm_max_mV']:7.1e}  {own}", file=out)
    row = {"case": case.name, "description": case.description, "target": case.target, "threads": threads,
           "reference": {k: ref[k] for k in ("label", "failed", "check")}, "sweep": sweep}
    if skipped is not None:
        print(f"  pybamm IDAKLU skipped: {skipped}", file=out)
        row["pybamm_skipped"] = skipped
    else:
        floor = _rms_max_mV(_dv(ref, pyb[RTOLS[-1]]))
        row["reference_vs_pybamm_tightest_mV"] = floor
        print(f"  reference vs pybamm at rtol {RTOLS[-1]:.0e}: RMS {floor[0]:.3f} mV, max {floor[1]:.3f} mV: the "
              "two implementations' discretisations differ by this much, the floor of 'pybamm vs ref'", file=out)
    row["agreement"] = "; ".join(f"rtol {e['rtol']:.0e}: ratio {e.get('ratio', float('nan')):.1f}x, battctl "
                                 f"{e['ours_rms_mV']:.2e} mV, pybamm {e['pybamm_rms_mV']:.2e} mV RMS" for e in sweep)
    return row


CASES = [
    Case("dfn_tol", "dfn_match (same cell, no SEI, 1C for 3580 s, x 20/20/20, r 20/20) at rtol 1e-4 .. 1e-8, "
         "atol = rtol/100: speed and voltage error of both codes", setup_match, ours_match,
         target=">= 10x faster than PyBaMM IDAKLU at every rtol (issue 23); errors against one tight solution", repeats=5, run=_run),
]
