"""Benchmarks on an imported cell: PyBaMM's Chen2020 set (LG M50, NMC811/graphite-SiOx) in both codes.

battctl solves :func:`battctl.params.from_pybamm` of the set, PyBaMM its own DFN on the set, at equal
mesh (20 cells in every domain) and tolerances, no SEI and no film resistance on either side
(:mod:`battctl.bench.pybamm_cells`, whose docstring says what differs: the particle-surface
extrapolation and the face coefficients).  Each case times one solve of the built model on both sides
(set-up excluded: the DFN object; PyBaMM's build, discretisation and first solve) and prints the voltage
agreement, and beside it the agreement at equal discretisation (battctl with
``surface="extrapolate"``, PyBaMM with harmonic face coefficients; both solved once in the set-up,
untimed).

- ``chen_1c`` / ``chen_1c_tol4``: 1C (5 A) discharge from a full cell to 2.5 V, rtol 1e-6 / 1e-4.
- ``chen_cccv``: C/2 charge to 4.2 V and a hold until C/50 from an empty cell (PyBaMM: an Experiment,
  whose every solve re-runs its two steps).
- ``chen_drive``: 1 h of the runner's 1-Hz current profile scaled to 5 Ah, from SOC 0.6, through
  ``Simulator.step`` (3600 steps), voltages at the same instants; rtol 1e-4.
- ``chen_1c_0C`` / ``chen_1c_45C``: the 1C discharge at 273.15 K and 318.15 K with the set's Arrhenius
  terms.
"""
from __future__ import annotations

from .runner import Case

PYBAMM_CHEN = "pybamm IDAKLU (Chen2020)"


def _setup(kind: str, rtol, atol, equal: dict):
    def setup() -> dict:
        import pybamm  # ImportError -> the runner reports "skipped" (the set's numbers come from PyBaMM)

        from ..params import from_pybamm
        from . import pybamm_cells as pc

        pv = pybamm.ParameterValues("Chen2020")
        cell = from_pybamm(pv, name="Chen2020")
        equal["comparison"] = pc.compare(pc.run_battctl(cell, kind, rtol=rtol, atol=atol, surface="extrapolate"),
                                         pc.run_pybamm(pv, kind, cell, rtol=rtol, atol=atol, harmonic=True), kind)
        return {"kind": kind, "ours": pc.battctl_solver(cell, kind, rtol=rtol, atol=atol),
                "pybamm": pc.pybamm_solver(pv, kind, cell, rtol=rtol, atol=atol)}
    return setup


def _ours(inp: dict):
    return inp["ours"]()


def _ref(inp: dict):
    return inp["pybamm"]()


def _agreement(c) -> str:
    line = (f"RMS dV {c.rms_mV:.2f} mV, max {c.max_mV:.2f} mV over [{c.window_s[0]:.0f}, {c.window_s[1]:.0f}] s; "
            f"end battctl {c.end_battctl_s:.0f} s, PyBaMM {c.end_pybamm_s:.0f} s")
    if c.cv_current_rms_rel == c.cv_current_rms_rel:
        line += f"; CV current RMS {100 * c.cv_current_rms_rel:.2f} % of C/50"
    return line + (f"; {c.note}" if c.note else "")


def _checker(equal: dict):
    def check(ours, refs) -> str:
        from .pybamm_cells import compare

        r = refs.get(PYBAMM_CHEN)
        if r is None:
            return "PyBaMM not run"
        line = (f"{_agreement(compare(ours, r, ours.kind))}; PyBaMM set-up {r.setup_s:.1f} s (same cell, two "
                f"implementations, each on its own discretisation)")
        if "comparison" in equal:
            line += (f"; at equal discretisation (battctl surface='extrapolate', PyBaMM harmonic faces): "
                     f"{_agreement(equal['comparison'])}")
        return line
    return check


def _make(name: str, description: str, kind: str, repeats: int, rtol=None, atol=None) -> Case:
    equal: dict = {}   # filled by the set-up, read by the check
    return Case(name, description, _setup(kind, rtol, atol, equal), _ours, {PYBAMM_CHEN: _ref}, _checker(equal),
                target=">= 10x faster than PyBaMM IDAKLU at equal mesh and tolerance", repeats=repeats,
                ref_repeats=repeats)


CASES = [
    _make("chen_1c", "Chen2020 (imported) in battctl and PyBaMM: 1C discharge to 2.5 V; x 20/20/20, r 20/20, "
          "rtol 1e-6", "1c", 7),
    _make("chen_1c_tol4", "as chen_1c at rtol 1e-4, atol 1e-6", "1c", 7, 1e-4, 1e-6),
    _make("chen_cccv", "Chen2020: C/2 CC charge to 4.2 V, CV hold to C/50; rtol 1e-6", "cccv", 5),
    _make("chen_drive", "Chen2020: 1 h of 1-Hz current (3600 Simulator.step calls), SOC 0.6; rtol 1e-4", "drive", 3),
    _make("chen_1c_0C", "Chen2020: 1C discharge at 0 degC (Arrhenius kinetics); rtol 1e-6", "1c_0C", 5),
    _make("chen_1c_45C", "Chen2020: 1C discharge at 45 degC (Arrhenius kinetics); rtol 1e-6", "1c_45C", 5),
]
