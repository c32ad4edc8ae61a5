"""Benchmarks of the DFN cell model against PyBaMM's DFN on its IDAKLU solver.

- ``dfn_match`` / ``dfn_match_tol4``: battctl's own cell in both codes, 1C for 3580 s, no SEI.
- ``dfn_1c``: 1C discharge to the 2.0 V cut-off from a rested full cell, with SEI growth.
- ``dfn_drive``: a 1-hour, 1-Hz current profile through the stepping interface, battctl's cell in both
  codes without SEI (the exporter has no SEI); ``dfn_drive_default`` with SEI on the default mesh.
- ``dfn_petlion``: PETLION's published case (10 cells per domain in x and r, rtol 1e-3, 1C
  discharge, no SEI); PETLION reports a 2.6 ms median (Berliner et al., J. Electrochem. Soc. 168
  (2021) 090504; README / getting_started notebook of MarcBerliner/PETLION.jl) -- it is not run here.
- ``dfn_tol`` (:mod:`battctl.bench.case_dfn_tol`): ``dfn_match`` at rtol 1e-4 .. 1e-8.

battctl runs on its default integrator (its own BDF, ``csrc/dfn/bdf/bdf.c``); the same model on SUNDIALS
IDA (``integrator="ida"``) is timed beside it as a second reference, and the agreement line gives the
RMS voltage error of both against battctl-on-IDA at rtol 1e-7 ("tight"; 1e-8 fails on the drive profile)
on the same mesh: the accuracy each buys at the tolerance the case sets.

PyBaMM (the ``bench`` extra) solves its DFN with the same mesh sizes, the same discretisation (finite
volumes on uniform meshes in the particles too: :func:`battctl.params.pybamm_export.pybamm_fv_discretisation`;
PyBaMM >= 26 defaults to a polynomial Galerkin method there) and the same tolerances.  Where both codes
solve battctl's cell (:func:`battctl.params.pybamm_export.pybamm_parameters`, no SEI) the agreement line
is a comparison of two implementations; ``dfn_1c`` keeps PyBaMM's A123 set ``Prada2013`` with the SEI
block of its ``Ramadass2004`` set (the exporter has no SEI), so its voltage line says "not comparable
(different cell)" and its ratio is marked as a different-cell one.  Timings exclude set-up on both sides
(PyBaMM: model build, discretisation and solver set-up; battctl: simulator creation); set-up times are
printed in the agreement line.  Without PyBaMM the reference is reported as skipped.
"""
from __future__ import annotations

import time

import numpy as np

from .runner import Case

MESH_PYBAMM = dict(n_neg=20, n_sep=20, n_pos=20, n_r_neg=20, n_r_pos=20)
MESH_PETLION = dict(n_neg=10, n_sep=10, n_pos=10, n_r_neg=10, n_r_pos=10)
MESH_DEFAULT = MESH_PETLION  # battctl's default mesh (DFNOptions) is PETLION's
RAMP_S = 1e-6  # width of the current's ramps in PyBaMM's interpolant of a zero-order hold
DIFFERENT_CELL = "different cell (Prada2013): not an equal-problem ratio"


def drive_profile(seed: int = 2011, duration_s: int = 3600, capacity_Ah: float = 2.3) -> np.ndarray:
    """A synthetic 1-Hz drive-cycle-like cell current [A] (seeded; mean 0.2C discharge).

    Levels held 1-10 s, drawn uniformly between a 2C charge (regeneration) and a 3C discharge,
    then shifted to a mean discharge of 0.2C -- the rate range of a PHEV cell on a city cycle.
    """
    rng = np.random.default_rng(seed)
    out = np.empty(duration_s)
    k = 0
    while k < duration_s:
        d = int(rng.integers(1, 11))
        out[k:k + d] = rng.uniform(-2.0, 3.0) * capacity_Ah
        k += d
    return out - out.mean() + 0.2 * capacity_Ah


def drive_times(n_steps: int) -> np.ndarray:
    """The instants both codes report on a 1-Hz profile: 1, 2, ..., n [s], each the end of a step.

    battctl's ``Simulator.step`` returns the voltage at the end of step k, under the current held over
    [k - 1, k]; PyBaMM is stopped and sampled at the same instants (see :func:`zoh_knots`).
    """
    return np.arange(1, n_steps + 1, dtype=float)


def zoh_knots(profile: np.ndarray, ramp_s: float = RAMP_S) -> tuple[np.ndarray, np.ndarray]:
    """Knots (t [s], I [A]) of a linear interpolant that holds ``profile[k]`` over step k (1-Hz).

    The change to the next level ramps over [k, k + ramp_s], after the instant k: at t = k the
    interpolant still equals ``profile[k - 1]``, the current battctl held up to its sample k, so
    PyBaMM's voltage at :func:`drive_times` is taken before each change, as battctl's is.  (A ramp
    over [k - ramp_s, k] samples it just after the change: ~38 mV RMS of pure sampling offset on the
    drive profile.)  The knot times are also IDAKLU's stop points (``t_eval``), so that each ramp is
    integrated as a segment of its own (with stops at the instants k only, IDAKLU failed in the first
    ramp it stepped into: repeated error-test failures at t = 8 s, rtol 1e-4).

    Parameters
    ----------
    profile : numpy.ndarray
        Current of each 1-s step [A].
    ramp_s : float
        Width of each ramp [s].

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Knot times from 0 to ``len(profile)`` and currents.
    """
    prof = np.asarray(profile, dtype=float)
    edges = np.arange(1, len(prof), dtype=float)
    t = np.concatenate(([0.0], np.column_stack((edges, edges + ramp_s)).ravel(), [float(len(prof))]))
    return t, np.repeat(prof, 2)


def _dv(a: dict, b: dict, margin_s: float = 0.0) -> np.ndarray:
    """V of ``a`` minus V of ``b`` [V] at ``a``'s output times up to the shorter run's end - margin."""
    t_end = min(a["t"][-1], b["t"][-1]) - margin_s
    tt = a["t"][a["t"] <= t_end]
    return np.interp(tt, a["t"], a["V"]) - np.interp(tt, b["t"], b["V"])


def _rms_max_mV(dv: np.ndarray) -> tuple[float, float]:
    return float(np.sqrt(np.mean(dv ** 2)) * 1e3), float(np.abs(dv).max() * 1e3)


# ------------------------------------------------------------------ battctl side
def _same_cell_sei():
    """The SEI set of battctl's cell as PyBaMM's DFN without SEI sees it: no film, no film resistance."""
    from battctl.params import NO_SEI

    return NO_SEI.replace(resistance_sei_ohm_m2=0.0)


def _setup(mesh: dict, rtol: float, atol: float, sei: bool, same_cell: bool = False) -> dict:
    """Simulators of one case: battctl (timed), battctl on IDA and the tight IDA solution (rtol 1e-7)."""
    from battctl.cell import DFN
    from battctl.cell.dfn import Simulator
    from battctl.params import NO_SEI, SEI_RAMADASS2004

    t0 = time.perf_counter()
    sei_set = SEI_RAMADASS2004 if sei else (_same_cell_sei() if same_cell else NO_SEI)
    model = DFN(sei=sei_set, rtol=rtol, atol=atol, **mesh)
    sim = Simulator(model)
    setup_s = time.perf_counter() - t0
    ida = Simulator(DFN(sei=sei_set, rtol=rtol, atol=atol, integrator="ida", **mesh))
    tight = Simulator(DFN(sei=sei_set, rtol=1e-7, atol=1e-8, integrator="ida", **mesh))
    return {"model": model, "sim": sim, "sim_ida": ida, "sim_tight": tight, "setup_s": setup_s, "mesh": mesh,
            "rtol": rtol, "atol": atol, "sei": sei, "same_cell": same_cell, "profile": drive_profile()}


def _on(sim_key: str, run):
    """``run`` on another of the set-up's simulators (battctl on IDA, or the tight solution)."""
    def go(inp: dict):
        return run({**inp, "sim": inp[sim_key]})
    return go


def _tight(inp: dict, run) -> dict:
    """The rtol 1e-7 IDA solution of this case (computed once, not timed)."""
    if "tight" not in inp:
        inp["tight"] = run({**inp, "sim": inp["sim_tight"]})
    return inp["tight"]


def _accuracy(ours, refs, tight, margin_s: float) -> str:
    """RMS voltage error [mV] of battctl (default integrator) and battctl-on-IDA against the tight solution."""
    out = []
    for name, r in (("battctl", ours), ("battctl IDA", refs.get(IDA_REF))):
        if r is not None:
            out.append(f"{name} {_rms_max_mV(_dv(r, tight, margin_s))[0]:.3f} mV")
    return "RMS dV vs tight (IDA rtol 1e-7): " + ", ".join(out)


def _ours_discharge(inp: dict):
    from battctl.cell.dfn import _limits

    sim = inp["sim"]
    sim.rest_at(1.0)
    out, _, term, _ = sim._run_raw(np.array([0.0, 8000.0]), np.array([0.0]), np.array([2.3]),
                                   np.linspace(0.0, 8000.0, 801), _limits(2.0, 3.6), False)
    return {"t": out[:, 0], "V": out[:, 1], "term": term, "setup_s": inp["setup_s"]}


def _ours_drive(inp: dict):
    sim = inp["sim"]
    sim.rest_at(0.8)
    prof = inp["profile"]
    V = np.empty(len(prof))
    for k, current in enumerate(prof):
        V[k] = sim.step(1.0, current_A=float(current)).voltage_V  # at t = k + 1, the end of step k
    return {"t": drive_times(len(prof)), "V": V, "setup_s": inp["setup_s"]}


# ------------------------------------------------------------------ PyBaMM side
def _pybamm_values(inp: dict, pybamm):
    """PyBaMM's parameter values of the case: battctl's cell (at the case's initial SOC) or Prada2013."""
    from battctl.params.pybamm_export import pybamm_parameters

    if not inp["same_cell"]:
        pv = pybamm.ParameterValues("Prada2013")
        if inp["sei"]:
            ram = pybamm.ParameterValues("Ramadass2004")
            extra = {k: v for k, v in ram.items() if k not in pv.keys()}
            try:
                pv.update(extra, check_already_exists=False)  # PyBaMM < 26
            except TypeError:
                pv.update(extra)  # PyBaMM >= 26 adds new parameters by default
        return pv
    pv = pybamm_parameters(inp["model"].cell)
    theta_n, theta_p = inp["model"].stoichiometry(inp["soc0"])  # battctl's SOC, not PyBaMM's eSOH one
    c = inp["model"].cell
    pv.update({"Initial concentration in negative electrode [mol.m-3]": float(theta_n) * c.conc_max_neg_mol_m3,
               "Initial concentration in positive electrode [mol.m-3]": float(theta_p) * c.conc_max_pos_mol_m3})
    return pv


def _pybamm_setup(inp: dict, kind: str) -> None:
    import pybamm  # ImportError -> the runner reports "skipped"

    from battctl.params.pybamm_export import pybamm_fv_discretisation

    t0 = time.perf_counter()
    options = {"SEI": "reaction limited"} if inp["sei"] else {}
    model = pybamm.lithium_ion.DFN(options=options)
    pv = _pybamm_values(inp, pybamm)
    initial_soc = None
    # t_eval are IDAKLU stop points: the profile's knots (instants and ramp ends), only the ends otherwise
    t_eval = np.array([0.0, 3580.0]) if kind == "match" else np.array([0.0, 8000.0])
    if kind == "drive":
        knots = zoh_knots(inp["profile"])
        pv["Current function [A]"] = pybamm.Interpolant(*knots, pybamm.t, interpolator="linear")
        t_eval = knots[0]
        initial_soc = None if inp["same_cell"] else 0.8
    else:
        pv["Current function [A]"] = 2.3
    m = inp["mesh"]
    var_pts = {"x_n": m["n_neg"], "x_s": m["n_sep"], "x_p": m["n_pos"], "r_n": m["n_r_neg"], "r_p": m["n_r_pos"]}
    solver = pybamm.IDAKLUSolver(rtol=inp["rtol"], atol=inp["atol"])
    sim = pybamm.Simulation(model, parameter_values=pv, var_pts=var_pts, solver=solver,
                            **pybamm_fv_discretisation(model))
    t_interp = np.linspace(0.0, 3580.0, 359) if kind == "match" else (t_eval if kind == "drive" else None)
    sol = sim.solve(t_eval, initial_soc=initial_soc)  # builds, discretises, sets up, solves (cold)
    inp["pb"] = {"sim": sim, "solver": solver, "t_eval": t_eval, "t_interp": t_interp,
                 "setup_s": time.perf_counter() - t0, "initial_soc": initial_soc}
    inp["pb_first"] = sol


def _pybamm(kind: str):
    def run(inp: dict):
        if "pb" not in inp:
            _pybamm_setup(inp, kind)
        pb = inp["pb"]
        sol = pb["solver"].solve(pb["sim"].built_model, pb["t_eval"], t_interp=pb["t_interp"])
        return {"t": np.asarray(sol.t), "V": np.asarray(sol["Voltage [V]"].entries), "setup_s": pb["setup_s"]}
    return run


IDA_REF = "battctl on SUNDIALS IDA"
PYBAMM_SAME = "pybamm IDAKLU (same cell)"
PYBAMM_PRADA = "pybamm IDAKLU (Prada2013)"
MARGIN_S = {"match": 0.0, "drive": 0.0, "1c": 10.0}  # discharges to a cut-off: not the last 10 s (the knee)


def _check(kind: str):
    """The agreement line of a case of this kind: end, set-up, accuracy, and each PyBaMM run."""
    def check(ours, refs) -> str:
        parts = [f"battctl: end {ours['t'][-1]:.0f} s, set-up {ours['setup_s'] * 1e3:.1f} ms"]
        if "tight" in ours:
            parts.append(_accuracy(ours, refs, ours["tight"], MARGIN_S[kind]))
        for name, r in refs.items():
            if name == IDA_REF:
                continue
            head = f"{name}: set-up + first solve {r['setup_s']:.2f} s, end {r['t'][-1]:.0f} s"
            if name == PYBAMM_PRADA:
                parts.append(f"{head}, voltage: not comparable (different cell)")
                continue
            dv = _dv(ours, r, MARGIN_S[kind])
            rms, mx = _rms_max_mV(dv)
            t = ours["t"][:len(dv)]
            parts.append(f"{head}, RMS dV {rms:.3f} mV, max {mx:.3f} mV at {len(dv)} instants in "
                         f"[{t[0]:.0f}, {t[-1]:.0f}] s (same cell, two implementations)")
        return "; ".join(parts)
    return check


def _with_tight(run):
    """``run``, with the tight solution of the case attached to its result (for the accuracy line)."""
    def go(inp: dict):
        res = run(inp)
        res["tight"] = _tight(inp, run)
        return res
    return go


def _make(name, description, setup, ours, kind, target, repeats, pybamm="same"):
    """A DFN case: battctl timed against battctl-on-IDA and PyBaMM ("same", "prada" or None)."""
    refs = {IDA_REF: _on("sim_ida", ours)}
    notes = {}
    if pybamm == "same":
        refs[PYBAMM_SAME] = _pybamm(kind)
    elif pybamm == "prada":
        refs[PYBAMM_PRADA] = _pybamm(kind)
        notes[PYBAMM_PRADA] = DIFFERENT_CELL
    timed = ours if kind == "match" else _with_tight(ours)
    return Case(name, description, setup, timed, refs, _check(kind), target=target, repeats=repeats,
                ref_repeats=repeats, ref_notes=notes)


def setup_match(rtol: float = 1e-6, atol: float = 1e-8) -> dict:
    """Inputs of ``dfn_match``: battctl's cell without SEI on the 20-cell mesh, from a full cell.

    Parameters
    ----------
    rtol, atol : float
        Tolerances of battctl (both integrators) and of PyBaMM's IDAKLU.

    Returns
    -------
    dict
        The set-up's simulators and settings (see ``_setup``).
    """
    return {**_setup(MESH_PYBAMM, rtol, atol, False, same_cell=True), "soc0": 1.0}


def _setup_match_default_tol() -> dict:
    return setup_match(1e-4, 1e-6)


def ours_match(inp: dict) -> dict:
    """battctl's run of ``dfn_match``: 1C (2.3 A) for 3580 s from rest at SOC 1, 359 outputs.

    Parameters
    ----------
    inp : dict
        From :func:`setup_match` (``inp["sim"]`` is the simulator run).

    Returns
    -------
    dict
        ``t`` [s], ``V`` [V], termination code and the set-up time.
    """
    from battctl.cell.dfn import _limits

    sim = inp["sim"]
    sim.rest_at(1.0)
    t = np.linspace(0.0, 3580.0, 359)
    out, _, term, _ = sim._run_raw(np.array([0.0, 3580.0]), np.array([0.0]), np.array([2.3]), t,
                                   _limits(2.0, 3.6), False)
    return {"t": out[:, 0], "V": out[:, 1], "term": term, "setup_s": inp["setup_s"]}


def _setup_1c() -> dict:
    return _setup(MESH_PYBAMM, 1e-4, 1e-6, True)


def _setup_drive() -> dict:
    return {**_setup(MESH_PYBAMM, 1e-4, 1e-6, False, same_cell=True), "soc0": 0.8}


def _setup_drive_default_mesh() -> dict:
    return _setup(MESH_DEFAULT, 1e-4, 1e-6, True)


def _setup_petlion() -> dict:
    return {**_setup(MESH_PETLION, 1e-3, 1e-6, False, same_cell=True), "soc0": 1.0}


CASES = [
    _make("dfn_match", "same cell in battctl and PyBaMM (Table 2.1, no SEI): 1C for 3580 s; "
          "x 20/20/20, r 20/20, rtol 1e-6", setup_match, ours_match, "match",
          "agreement of two implementations (RMS dV); speed at equal mesh and tolerance", 5),
    _make("dfn_match_tol4", "as dfn_match at PyBaMM's default tolerances (rtol 1e-4, atol 1e-6)",
          _setup_match_default_tol, ours_match, "match", ">= 10x faster than PyBaMM IDAKLU", 7),
    _make("dfn_1c", "DFN + SEI, 1C discharge to 2.0 V; x 20/20/20, r 20/20, rtol 1e-4, atol 1e-6 "
          "(PyBaMM on another cell)", _setup_1c, _ours_discharge, "1c",
          ">= 10x faster than PyBaMM IDAKLU (solve only, same mesh and tolerances)", 7, pybamm="prada"),
    _make("dfn_drive", "same cell, no SEI: 1 h of 1-Hz current through Simulator.step (3600 steps); "
          "x 20/20/20, r 20/20, rtol 1e-4", _setup_drive, _ours_drive, "drive",
          ">= 10x faster than PyBaMM IDAKLU; voltages compared at the same instants", 3),
    _make("dfn_drive_default", "DFN + SEI, 1 h of 1-Hz current through Simulator.step on battctl's default mesh "
          "(x 10/10/10, r 10/10), rtol 1e-4, atol 1e-6", _setup_drive_default_mesh, _ours_drive, "drive",
          "1 h in < 0.18 s (1/20,000 real time) on one core", 5, pybamm=None),
    _make("dfn_petlion", "PETLION's case: DFN 10 cells per domain (x and r), rtol 1e-3, 1C discharge, "
          "no SEI (PyBaMM on the same cell)", _setup_petlion, _ours_discharge, "1c",
          "< 2.6 ms (PETLION's published median, JIT excluded)", 21),
]
