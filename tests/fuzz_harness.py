"""The fuzz suite's machinery (issue 16): hostile inputs against every ``battctl._core`` function and the
public entry points, each case in a child process so that a crash or a hang is caught and reported
with its input.

How a case runs.  A forked worker first runs :func:`warm_up`, which drives the public API through one
valid call of every ``_core`` function while a recording proxy keeps each call's arguments (the capsules
included, which cannot cross a pipe).  A case is then ``(target, [(position, hostile value spec), ...])``: the
worker takes the recorded arguments of ``target``, replaces the ones at the positions by the values the
specs describe (:func:`hostile`), calls, checks that no input array was mutated, and sends back the outcome.
The parent restarts a worker that died (a crash) or that does not answer within the timeout (a hang).

Outcomes that pass: a result, or ValueError / TypeError / MemoryError / battctl.SolverError whose
message names the argument (one of the function's parameter names, or the function's own name with its
parameter list, as ``bc_parse`` writes it).
"""
from __future__ import annotations

import multiprocessing as mp
import os
import traceback
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

#: What a case may raise (plus subclasses: battctl.NoAdmissibleControlError is a ValueError).
ALLOWED = ("ValueError", "TypeError", "MemoryError", "SolverError", "NoAdmissibleControlError")

#: Parameter names of every _core function (as its docstring and bc_parse call give them).
CORE_PARAMS = {
    "interp": "grids, values, nchan, points, mode, nthreads",
    "ida_check": "k1, k2, y0, y3_guess, tout, linsol, rtol, atol, max_steps",
    "have_klu": "",
    "dfn_model": "params, mesh, window, surface",
    "dfn_layout": "model",
    "dfn_residual": "model, y, yp, mode, value",
    "dfn_jacobian": "model, y, yp, cj, mode, value, floor, analytic",
    "dfn_mass": "model",
    "dfn_rest_state": "model, soc, delta",
    "dfn_curve": "model, slot, x",
    "dfn_new": "model, rtol, atol, linear_solver, jacobian, integrator, fallback, max_steps",
    "dfn_rest": "sim, t_s, soc, delta",
    "dfn_run": "sim, seg_t, seg_mode, seg_val, t_out, limits, want_y",
    "dfn_step": "sim, dt_s, mode, value, v_min, v_max, soc_min, soc_max",
    "dfn_power_step": "sim, power_W, dt_s, q_window_As, v_min, v_max",
    "dfn_get_state": "handle, sim",
    "dfn_set_state": "handle, sim, t_s, state",
    "dfn_stats": "handle, sim",
    "parallel_new": "model, ncell, n_cells, rtol, atol, max_steps",
    "parallel_rest": "cells, t, t_s, soc, delta",
    "parallel_run": "cells, seg_t, seg_I, seg_sw, t_out, limits",
    "parallel_residual": "model, sw, i0, v_hold, y, yp",
    "parallel_get_state": "handle, cells",
    "parallel_set_state": "handle, cells, t_s, state",
    "parallel_stats": "handle, cells",
    "mc_chain": "speed_grid, accel_grid, P, p_off, off_states, dt",
    "mc_simulate": "chain, seed, n_paths, max_steps, terminate, want_speeds, max_samples, grid, nthreads",
    "ddp_problem": "shape, alpha_soc, alpha_voltage, tables",
    "ddp_backward": "problem, step_table, forced, terminal, nthreads",
    "powersplit_model": "params, tables",
    "powersplit_pairs": "model, states, controls, detail, feas, nthreads",
    "powersplit_grid_mask": "model, states, controls, reject, feas, feasibility, nthreads",
    "powersplit_grid_csr": "model, states, controls, feas, feasibility, mask, indptr, nthreads",
    "pack_eval": "model, power_W, soc",
    "sdp_locate": "grids3, grids, next_state, nthreads",
    "sdp_problem": "grids3, grids, na, indptr, controls, base, t, P, p_off, empty_cost, fill_src",
    "sdp_reachable": "problem",
    "sdp_improve": "problem, g, stage_cost, J, nthreads, ctrl",
    "sdp_evaluate": "problem, g, stage_cost, pos, J, max_iter, tol, nthreads",
    "phev_stage_cost": "kind, health, params, film, soc, soc_next, fuel_g, voc, icell",
    "phev_controller": "model, feas, problem, grid_a, policy, J, controls, kind, health, params, film, reject, "
                       "mode, candidates",
    "phev_choose": "ctrl, x",
    "phev_explain": "ctrl, x, ids",
    "phev_run": "ctrl, speed, soc0, omega_e0, plant, sim, n_cells, q_window_As, v_min, v_max",
    "phev_evaluate": "ctrl, offsets, speeds, soc0, cs_threshold, plant, model, opts, n_cells, q_window_As, "
                     "v_min, v_max, nthreads",
}

#: Names that stand for an argument in messages: an element of it (a parameter of a packed vector, a
#: grid axis), filled from the C module's name tuples.
def aliases(target: str) -> list:
    from battctl import _core

    return {"phev_stage_cost": list(_core.PHEV_COST_PARAMS), "phev_controller": list(_core.PHEV_COST_PARAMS),
            "sdp_locate": ["omega_e", "grids"], "sdp_problem": ["omega_e", "grids"],
            "dfn_model": list(_core.DFN_PARAMS), "powersplit_model": list(_core.POWERSPLIT_PARAMS)
            + list(_core.POWERSPLIT_TABLES)}.get(target, [])


#: Runtime outcomes of a valid call on a hostile state: documented ValueErrors that carry a partial result.
RUNTIME = ("no admissible control",)

#: Arguments a function writes by design (outputs): sdp_improve's ctrl receives the control ids.
OUTPUTS = {"sdp_improve": {4}}

#: Hostile value specs (picklable); :func:`hostile` turns one into a value, given the argument it replaces.
SCALARS = ["nan", "inf", "-inf", "zero", "neg", "huge", "tiny", "int_huge", "int_neg", "int_2_63", "none", "str",
           "bool", "list", "tuple", "dict", "object", "other_capsule", "complex"]
ARRAYS = ["empty", "ndim+1", "ndim-1", "float32", "int32", "int64", "bool_arr", "complex_arr", "object_arr",
          "str_arr", "non_contig", "reversed", "read_only", "fortran", "nan_arr", "inf_arr", "shorter", "longer",
          "huge_vals", "neg_vals", "zeros"]
SPECS = SCALARS + ARRAYS


def hostile(spec: str, like: Any, capsules: list) -> Any:
    """The hostile value ``spec`` names, shaped after ``like`` (the valid argument it replaces)."""
    a = np.asarray(like) if isinstance(like, np.ndarray) else None
    if spec in SCALARS:
        return {"nan": float("nan"), "inf": float("inf"), "-inf": float("-inf"), "zero": 0, "neg": -1.0,
                "huge": 1e300, "tiny": 1e-300, "int_huge": 2 ** 70, "int_neg": -(2 ** 31) - 1, "int_2_63": 2 ** 63 - 1,
                "none": None, "str": "x", "bool": True, "list": [1.0, 2.0], "tuple": (1, 2, 3), "dict": {"a": 1},
                "object": object(), "complex": 1 + 2j,
                "other_capsule": next((c for c in capsules if c is not like), None)}[spec]
    if a is None:   # an array spec for a scalar argument: a small array
        a = np.array([1.0, 2.0, 3.0])
    if spec == "empty":
        return np.empty((0,) + a.shape[1:], dtype=a.dtype)
    if spec == "ndim+1":
        return a[None, ...]
    if spec == "ndim-1":
        return a.reshape(-1)[:1].reshape(()) if a.ndim <= 1 else a[0]
    if spec in ("float32", "int32", "int64"):
        return a.astype(spec) if a.dtype.kind != "O" else a
    if spec == "bool_arr":
        return a.astype(bool)
    if spec == "complex_arr":
        return a.astype(complex)
    if spec == "object_arr":
        return a.astype(object)
    if spec == "str_arr":
        return a.astype(str)
    if spec == "non_contig":
        big = np.repeat(a[..., None], 2, axis=-1) if a.ndim else np.array([a, a])
        return big[..., 0] if a.ndim else big[::2]
    if spec == "reversed":
        return a[::-1] if a.ndim else a
    if spec == "read_only":
        b = a.copy()
        b.flags.writeable = False
        return b
    if spec == "fortran":
        return np.asfortranarray(a)
    if spec in ("nan_arr", "inf_arr"):
        b = a.astype(float, copy=True) if a.dtype.kind not in "fc" else a.copy()
        if b.size:
            b.flat[b.size // 2] = np.nan if spec == "nan_arr" else np.inf
        return b
    if spec == "shorter":
        return a[:-1] if a.ndim and len(a) else a
    if spec == "longer":
        return np.concatenate([a, a[-1:]]) if a.ndim and len(a) else a
    if spec == "huge_vals":
        return np.full_like(a, 1e300 if a.dtype.kind == "f" else np.iinfo(a.dtype).max if a.dtype.kind in "iu" else 1)
    if spec == "neg_vals":
        return -np.abs(a) - 1 if a.dtype.kind in "fi" else a
    if spec == "zeros":
        return np.zeros_like(a)
    raise KeyError(spec)


@dataclass
class Outcome:
    kind: str                    # "ok", "raised", "crash", "hang", "mutated", "harness"
    exc: str = ""
    message: str = ""
    detail: str = ""


def _snapshot(args) -> list:
    return [(i, a.copy()) for i, a in enumerate(args) if isinstance(a, np.ndarray)]


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind in "fc":
        return np.array_equal(a, b, equal_nan=True)
    if a.dtype.kind == "O":
        return all(x is y or x == y or (x != x and y != y) for x, y in zip(a.ravel(), b.ravel()))
    return np.array_equal(a, b)


def _mutated(args, snap) -> Optional[int]:
    for i, before in snap:
        if not _same(args[i], before):
            return i
    return None


class _Recorder:
    """Wraps every function of battctl._core and keeps the first call's arguments of each."""

    def __init__(self):
        from battctl import _core

        self.core = _core
        self.calls: dict = {}
        self.orig = {n: getattr(_core, n) for n in CORE_PARAMS}
        for n, f in self.orig.items():
            setattr(_core, n, self._wrap(n, f))

    def _wrap(self, name, f):
        def rec(*args):
            out = f(*args)
            self.calls.setdefault(name, tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args))
            return out
        return rec

    def restore(self):
        for n, f in self.orig.items():
            setattr(self.core, n, f)


def warm_up() -> dict:
    """One valid call of every _core function through the public API (and, where no public function
    calls it, directly); returns name -> recorded argument tuple."""
    import warnings

    warnings.simplefilter("ignore")
    import battctl
    from battctl import _core
    from battctl import cycles as bc
    from battctl.cell import DFN, CC, Profile, simulate
    from battctl.cell.options import DFNOptions, Mesh
    from battctl.cell.parallel import ParallelCells
    from battctl.dp import SDPSolver
    from battctl.dp.synthetic import synthetic_problem
    from battctl.ida_check import solve as ida_solve
    from battctl.pack.dfn_plant import DFNPackPlant
    from battctl.phev.closed_loop import PolicyController, simulate_policy
    from battctl.phev.problem import CostSpec, PHEVGrid, build_problem

    battctl.set_num_threads(1)
    r = _Recorder()
    try:
        battctl.GridInterpolator([np.linspace(0, 1, 4)] * 2, np.arange(16.0).reshape(4, 4))(np.full((3, 2), 0.5))
        ida_solve(np.array([1.0, 2.0]))
        _core.have_klu()
        d = DFN(options=DFNOptions(mesh=Mesh(4, 3, 4, 4, 4)))
        simulate(d, [CC(2.3, duration_s=20.0), Profile(np.array([1.0, -1.0]), 1.0)], soc0=0.5)
        s = d.simulator(0.5)
        s.step(1.0, current_A=1.0)
        s.restore(s.snapshot())
        s.stats()
        d.rest_state(0.5)
        y = d.rest_state(0.5)
        _core.dfn_residual(d._model, y, np.zeros_like(y), 0, 1.0)
        _core.dfn_jacobian(d._model, y, np.zeros_like(y), 1.0, 0, 1.0, np.full_like(y, 1e-8))
        _core.dfn_mass(d._model)
        from battctl.params import A123_MOURA2011
        from battctl.params.curves import Curve
        xs = np.linspace(0.0, 1.0, 9)
        dt = DFN(A123_MOURA2011.replace(ocp_pos=Curve(xs, 3.45 - 0.1 * xs, name="ocp_pos"),
                                        diffusivity_e=Curve([1.0, 3000.0], [7e-10, 3e-10], name="diffusivity_e")),
                 options=DFNOptions(mesh=Mesh(3, 2, 3, 3, 3)))
        _core.dfn_curve(dt._model, 1, np.linspace(0.0, 1.0, 5))
        pp = ParallelCells(DFN(options=DFNOptions(mesh=Mesh(4, 3, 4, 4, 4), integrator="ida")), n_cells=2)
        pp.rest_at([0.4, 0.6])
        pp.run(pack_current_A=-2.3, configs=[3, 1], dt_s=5.0)
        _core.parallel_get_state(pp._cap)
        _core.parallel_set_state(pp._cap, *_core.parallel_get_state(pp._cap))
        _core.parallel_stats(pp._cap)
        yy = np.concatenate([y, y, [3.3]])
        _core.parallel_residual(d._model, np.array([1, 1], np.int32), -2.3, 3.3, yy, np.zeros_like(yy))
        chain = bc.fit_markov_chain(p_stop=0.02)
        bc.sample_cycles(chain, 2, seed=1, max_duration_s=300)
        from battctl.bench.case_ddp import _setup
        inp = _setup(steps=5, step=0.02)
        inp["solver"].solve(inp["i0"])
        sd = synthetic_problem((3, 3, 3, 2), (2, 2), density=0.6, seed=0)
        sol = SDPSolver(*sd["axes"], sd["indptr"], sd["controls"], sd["next_state"], sd["P"], sd["p_off"])
        sol.solve(sd["stage_cost"], progress=False)
        prob = build_problem(grid=PHEVGrid.coarse())
        pol, _ = prob.solve(CostSpec("blended"))
        from battctl.vehicle.admissible import build_admissible, default_control_grid, default_state_grid
        pt = prob.powertrain
        build_admissible(pt, default_state_grid(pt, 3), default_control_grid(pt, 3))
        pt.pack.evaluate(np.array([1000.0]), np.array([0.5]))
        ctrl = PolicyController(prob, pol)
        x = np.array([0.0, 5.0, 0.6, 0.0])
        _core.phev_choose(ctrl._c, x)
        _core.phev_explain(ctrl._c, x, np.array([0], np.int32))
        speed = np.r_[0.0, np.linspace(0, 10, 20), 0.0]
        simulate_policy(prob, pol, speed, 0.8)
        plant = DFNPackPlant(pt.pack, DFN(options=DFNOptions(mesh=Mesh(4, 3, 4, 4, 4), rtol=1e-4)))
        simulate_policy(prob, pol, speed, 0.8, plant=plant)
        plant(2000.0, 1.0)
        pt.transition(np.array([[100.0, 10.0, 0.6, 0.0]]), np.array([[50.0, -10.0]]))
        from battctl.phev import evaluate as E
        lib = bc.sample_cycles(chain, 2, seed=3, max_duration_s=120)
        E.evaluate(prob, pol, lib, progress=False)
    finally:
        r.restore()
    return r.calls


def _serve(conn, slow_dir=None):
    import battctl  # noqa: F401  (the signal handlers and threads as in the parent)

    try:
        calls = warm_up()
    except Exception:
        conn.send(("harness", traceback.format_exc()))
        return
    from battctl import _core

    capsules = [a for args in calls.values() for a in args if type(a).__name__ == "PyCapsule"]
    # stateful handles go back to their recorded state before every case (a case may leave a simulator
    # at a failure point; the next case must not inherit it)
    states = []
    for getter, setter, names in (("dfn_get_state", "dfn_set_state", ("dfn_rest", "dfn_run", "dfn_step",
                                                                          "dfn_power_step", "dfn_get_state",
                                                                          "dfn_set_state", "dfn_stats")),
                                  ("parallel_get_state", "parallel_set_state", ("parallel_rest", "parallel_run",
                                                                                "parallel_get_state",
                                                                                "parallel_set_state",
                                                                                "parallel_stats"))):
        handles = {id(calls[n][0]): calls[n][0] for n in names if n in calls}
        if getter == "dfn_get_state" and type(calls["phev_run"][5]).__name__ == "PyCapsule":
            handles[id(calls["phev_run"][5])] = calls["phev_run"][5]   # the DFN plant's simulator
        for h in handles.values():
            states.append((getattr(_core, setter), h, getattr(_core, getter)(h)))
    from fuzz_public import _param_names, _run_public, public_calls

    public = public_calls()
    if slow_dir is not None:   # the slow entry points (fuzz_slow.py); a hostile path (a str) lands in slow_dir
        from fuzz_slow import slow_calls

        os.chdir(slow_dir)
        try:
            public.update(slow_calls(slow_dir))
        except Exception:
            conn.send(("harness", traceback.format_exc()))
            return
    conn.send(("ready", ({n: len(a) for n, a in calls.items()}, {k: (list(v[1]), _param_names(v[0]))
                                                                  for k, v in public.items()})))
    while True:
        try:
            msg = conn.recv()
        except EOFError:
            return
        if msg is None:
            return
        if msg[0] == "rss":
            conn.send(("done", _rss_run(calls, capsules, states, *msg[1:])))
            continue
        if msg[0] == "public":
            try:
                out = _run_public(public, msg[1], msg[2], capsules)
            except Exception:
                out = Outcome("harness", detail=traceback.format_exc())
            conn.send(("done", out))
            continue
        target, mutations = msg
        for setter, h, (t, y) in states:
            setter(h, t, y)
        try:
            base = calls[target]
            args = list(base)
            for pos, spec in mutations:
                args[pos] = hostile(spec, base[pos], capsules)
            snap = _snapshot(args)
            try:
                getattr(_core, target)(*args)
                out = Outcome("ok")
            except BaseException as exc:  # noqa: BLE001  (KeyboardInterrupt included: a case must not raise it)
                out = Outcome("raised", type(exc).__name__, str(exc)[:500])
            m = _mutated(args, [(i, b) for i, b in snap if i not in OUTPUTS.get(target, ())])
            if m is not None:
                out = Outcome("mutated", out.exc, out.message, f"argument {m} changed")
        except Exception:
            out = Outcome("harness", detail=traceback.format_exc())
        conn.send(("done", out))


def _rss_bytes() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def _rss_run(calls, capsules, states, target, mutations, n, budget_s):
    """Call target (mutated) up to n times within budget_s: (calls made, RSS growth after the first tenth [B])."""
    import time

    from battctl import _core

    base = calls[target]
    args = list(base)
    for pos, spec in mutations:
        args[pos] = hostile(spec, base[pos], capsules)
    f = getattr(_core, target)

    def once():
        for setter, h, (t, y) in states:
            setter(h, t, y)
        try:
            f(*args)
        except Exception:   # noqa: BLE001  (the error path is what is measured)
            pass

    t0 = time.perf_counter()
    once()
    per = max(time.perf_counter() - t0, 1e-7)
    n = int(min(n, max(100, budget_s / per)))
    warm = max(1, n // 10)
    for _ in range(warm):
        once()
    r0 = _rss_bytes()
    for _ in range(n - warm):
        once()
    return (n, _rss_bytes() - r0)


@dataclass
class Runner:
    """A worker process that runs cases; restarted after a crash or a hang."""

    timeout: float = 60.0
    targets: dict = field(default_factory=dict)   # name -> number of arguments
    public: dict = field(default_factory=dict)    # public entry point -> its keyword names
    count: int = 0                                # cases run
    outcomes: dict = field(default_factory=dict)  # outcome class -> cases
    slow_dir: Optional[str] = None                # a folder: the worker also builds the slow entry points

    def __post_init__(self):
        self._ctx = mp.get_context("fork")
        self._start()

    def _start(self):
        self._parent, child = self._ctx.Pipe()
        self._proc = self._ctx.Process(target=_serve, args=(child, self.slow_dir), daemon=True)
        self._proc.start()
        child.close()
        if not self._parent.poll(600):
            raise RuntimeError("fuzz worker did not start")
        kind, payload = self._parent.recv()
        if kind != "ready":
            raise RuntimeError(f"fuzz worker failed to warm up:\n{payload}")
        self.targets, self.public = payload

    def run(self, target: str, mutations=(), public: bool = False) -> Outcome:
        """Call ``target`` with its recorded arguments, each (position, spec) of ``mutations`` applied."""
        out = self._run(target, mutations, public)
        self.count += 1
        key = out.exc if out.kind == "raised" else out.kind
        self.outcomes[key] = self.outcomes.get(key, 0) + 1
        return out

    def run_public(self, label: str, mutations=()) -> Outcome:
        """Call public entry point ``label`` with its valid keywords, each (name, spec) of mutations applied."""
        return self.run(label, mutations, public=True)

    def _run(self, target: str, mutations, public: bool = False) -> Outcome:
        try:
            self._parent.send(("public", target, list(mutations)) if public else (target, list(mutations)))
            if self._parent.poll(self.timeout):
                kind, out = self._parent.recv()
                return out
            self._proc.kill()
            self._proc.join()
            self._start()
            return Outcome("hang", detail=f"no answer in {self.timeout:g} s")
        except (EOFError, BrokenPipeError, ConnectionResetError):
            self._proc.join(5)
            code = self._proc.exitcode
            self._start()
            return Outcome("crash", detail=f"worker died with exit code {code}")

    def rss(self, target: str, mutations=(), n: int = 100_000, budget_s: float = 3.0):
        """(calls, RSS growth [B]) of up to n calls of target (mutated) in the worker, within budget_s."""
        self._parent.send(("rss", target, list(mutations), n, budget_s))
        if not self._parent.poll(budget_s * 20 + 60):
            raise RuntimeError(f"rss run of {target} did not answer")
        return self._parent.recv()[1]

    def close(self):
        try:
            self._parent.send(None)
        except (BrokenPipeError, OSError):
            pass
        self._proc.join(10)
        if self._proc.is_alive():
            self._proc.kill()


def acceptable(target: str, out: Outcome, names: Optional[list] = None) -> Optional[str]:
    """None if the outcome is acceptable, else why not (``names``: a public entry point's keywords)."""
    if out.kind == "ok":
        return None
    if out.kind != "raised":
        return f"{out.kind}: {out.detail or out.message}"
    if out.exc not in ALLOWED:
        return f"raised {out.exc}: {out.message}"
    if out.exc == "SolverError":   # a numerical failure: it says where (t_reached), not which argument
        return None
    if names is None:
        names = [n.strip() for n in CORE_PARAMS[target].split(",") if n.strip()] + aliases(target)
    msg = out.message
    if any(r in msg for r in RUNTIME):
        return None
    if not names or target in msg or any(n in msg for n in names):
        return None
    return f"{out.exc} does not name an argument of {target}({', '.join(names)}): {msg!r}"


def n_examples(default: int) -> int:
    """Examples per fuzz test: ``BATTCTL_FUZZ_EXAMPLES`` (``make fuzz``) or the slice's default."""
    return int(os.environ.get("BATTCTL_FUZZ_EXAMPLES", default))
