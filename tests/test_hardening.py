"""Hostile input at the C core, tight tolerances on IDA, and Ctrl-C during long kernels (issue 16).

``battctl._core`` is reachable by users, so it must reject what the public API rejects, with a
ValueError or TypeError that names the argument.  Long kernels poll for signals without the GIL and
stop with :class:`battctl.Interrupted` (a KeyboardInterrupt) that keeps what they finished.
"""
from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from battctl import Interrupted, _core
from battctl.cell.dfn import DFN, simulate
from battctl.cell.experiment import CC, Profile
from battctl.cell.options import DFNOptions, Mesh
from battctl.params import A123_MOURA2011, SEI_RAMADASS2004, pack

COARSE = Mesh(6, 4, 6, 6, 6)
WINDOW = (A123_MOURA2011.v_min_V, A123_MOURA2011.v_max_V)


@pytest.fixture(scope="module")
def sim():
    return DFN(options=DFNOptions(mesh=COARSE)).simulator(0.5)


def _limits(vmin=np.nan, vmax=np.nan, smin=np.nan, smax=np.nan, imin=np.nan):
    by = {"voltage_min": vmin, "voltage_max": vmax, "soc_min": smin, "soc_max": smax, "current_min": imin}
    return np.array([by[k] for k in _core.DFN_LIMITS])


# ---------------------------------------------------------------- the C core's own checks
@pytest.mark.parametrize("tout, word", [([], "at least one"), ([1.0, 0.5], "increasing"), ([1.0, np.nan], "finite"),
                                        ([0.0, 1.0], "> 0")])
def test_ida_check_rejects_output_times_before_the_kernel_reads_them(tout, word):
    # an empty array used to reach IDACalcIC(tout[0]) unchecked: a heap read out of bounds
    with pytest.raises(ValueError, match=f"tout.*{word}"):
        _core.ida_check(0.8, 0.3, 1.0, 0.25, np.array(tout, dtype=float), 0, 1e-6, 1e-8, 0)
    with pytest.raises(ValueError, match="k1, k2"):
        _core.ida_check(0.8, 0.8, 1.0, 0.25, np.array([1.0]), 0, 1e-6, 1e-8, 0)


def test_messages_print_the_offending_number(sim):
    """PyErr_Format has no %g: the messages used to print a literal '%g' instead of the value."""
    t, y = _core.dfn_get_state(sim._cap)
    with pytest.raises(ValueError, match=r"t_s: must be finite, got nan") as e:
        _core.dfn_set_state(sim._cap, float("nan"), y)
    assert "%g" not in str(e.value)
    bad = y.copy()
    bad[3] = np.inf
    with pytest.raises(ValueError, match=r"state: element 3 is not finite \(inf\)"):
        _core.dfn_set_state(sim._cap, 0.0, bad)
    with pytest.raises(ValueError, match=r"soc: must be in \[0, 1\], got 1.5"):
        _core.dfn_rest(sim._cap, 0.0, 1.5, None)


@pytest.mark.parametrize("volts", [0.0, -5.0, 1.0, 5.0])
def test_core_refuses_voltage_holds_outside_the_cell_window(sim, volts):
    """0 V and -5 V holds used to drain the cell to SOC 0; the window now lives in the model capsule."""
    before = _core.dfn_get_state(sim._cap)
    volt = _core.DFN_MODES.index("voltage")
    with pytest.raises(ValueError, match=r"value: a voltage hold of .* outside the cell's window \[2, 3.6\]"):
        _core.dfn_step(sim._cap, 10.0, volt, volts, np.nan, np.nan, np.nan, np.nan)
    t = np.array([0.0, 10.0, 20.0])
    with pytest.raises(ValueError, match="seg_val"):
        _core.dfn_run(sim._cap, t, np.array([0, volt], np.int32), np.array([1.0, volts]), t, _limits(), False)
    after = _core.dfn_get_state(sim._cap)
    assert after[0] == before[0] and np.array_equal(after[1], before[1])   # nothing ran


def test_core_refuses_empty_windows(sim):
    cur = _core.DFN_MODES.index("current")
    with pytest.raises(ValueError, match=r"v_min/v_max.*: the window is empty \(voltage_min 3.6 .. voltage_max 2\)"):
        _core.dfn_step(sim._cap, 10.0, cur, 1.0, 3.6, 2.0, np.nan, np.nan)
    with pytest.raises(ValueError, match=r"soc_min/soc_max: the window is empty \(soc_min 0.8 .. soc_max 0.2\)"):
        _core.dfn_step(sim._cap, 10.0, cur, 1.0, 2.0, 3.6, 0.8, 0.2)
    t = np.array([0.0, 10.0])
    with pytest.raises(ValueError, match="limits: the window is empty"):
        _core.dfn_run(sim._cap, t, np.array([cur], np.int32), np.array([1.0]), t, _limits(3.0, 3.0), False)
    with pytest.raises(ValueError, match="v_min, v_max"):
        _core.dfn_power_step(sim._cap, 1.0, 1.0, 8280.0, 3.6, 2.0)
    # a window that is not empty still runs, and a voltage hold inside the window charges the cell
    volt = _core.DFN_MODES.index("voltage")
    row, *_ = _core.dfn_step(sim._cap, 10.0, volt, 3.5, np.nan, np.nan, np.nan, np.nan)
    assert row[1] == pytest.approx(3.5) and row[2] < 0      # (t, V, I, ...): charging current


def test_model_capsule_bounds_mesh_and_window():
    p = pack(A123_MOURA2011, SEI_RAMADASS2004)
    with pytest.raises(ValueError, match="mesh: at most 2000 cells per region"):
        _core.dfn_model(p, (10 ** 6, 4, 6, 6, 6), WINDOW)
    with pytest.raises(TypeError, match="mesh"):
        _core.dfn_model(p, [6, 4, 6, 6, 6], WINDOW)
    with pytest.raises(TypeError):
        _core.dfn_model(p, (6.0, 4, 6, 6, 6), WINDOW)
    for w in ((3.6, 2.0), (0.0, 3.6), (2.0, np.inf), (np.nan, 3.6)):
        with pytest.raises(ValueError, match="window"):
            _core.dfn_model(p, (6, 4, 6, 6, 6), w)
    # the public API takes a list as a mesh (it builds the tuple)
    assert DFN(options=DFNOptions(mesh=Mesh(*[6, 4, 6, 6, 6]))).n_states > 0


def test_csr_pointer_that_disagrees_with_the_mask_is_a_value_error():
    """It used to reach the kernel, which stopped with BC_EINTERNAL (RuntimeError)."""
    from battctl.vehicle import Powertrain
    from battctl.vehicle.admissible import AXES, default_control_grid, default_state_grid, flatten_grid

    pt = Powertrain()
    sa, ca = default_state_grid(pt, 5), default_control_grid(pt, 5)
    states = flatten_grid([sa[k] for k in AXES])
    controls = flatten_grid(list(ca.values()))
    mask, counts = _core.powersplit_grid_mask(pt.c_model, states, controls, 0, None, 1)
    s = int(np.flatnonzero(counts > 0)[0])
    indptr = np.zeros(len(states) + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    ok = _core.powersplit_grid_csr(pt.c_model, states, controls, None, mask, indptr, 1)
    assert len(ok[0]) == counts.sum()
    bad = indptr.copy()
    bad[s + 1:] -= 1                      # state s loses a pair the mask admits
    with pytest.raises(ValueError, match=f"indptr: state {s} has {counts[s] - 1} pairs, but the mask admits"):
        _core.powersplit_grid_csr(pt.c_model, states, controls, None, mask, bad, 1)


# ---------------------------------------------------------------- IDA at tight tolerances
@pytest.mark.parametrize("rtol", [1e-9, 1e-10])
def test_ida_at_tight_tolerance_starts_charges_and_current_reversals(rtol):
    """A fixed first step of 0.1 s after each input change failed IDA's error test ten times over at
    rtol <= 1e-9 ("error test failed repeatedly" at t = 0 and at the reversal); the step now scales
    with sqrt(rtol).  The answer agrees with the BDF at the same tolerance."""
    steps = [CC(-2.3, duration_s=60.0), CC(4.6, duration_s=30.0), Profile(np.tile([2.3, -2.3], 10), 1.0)]
    ida = simulate(DFN(options=DFNOptions(mesh=COARSE, integrator="ida", rtol=rtol, atol=rtol * 1e-2)), steps,
                   soc0=0.2, output_period_s=1.0)
    bdf = simulate(DFN(options=DFNOptions(mesh=COARSE, integrator="bdf", rtol=rtol, atol=rtol * 1e-2)), steps,
                   soc0=0.2, output_period_s=1.0)
    assert ida.termination == ["end"] * 3
    np.testing.assert_allclose(ida.time_s, bdf.time_s)
    assert np.max(np.abs(ida.voltage_V - bdf.voltage_V)) < 1e-6


# ---------------------------------------------------------------- Ctrl-C
class _SigintAfter:
    """Send SIGINT to this process after `delay` s, unless the block finished first."""

    def __init__(self, delay: float = 0.3):
        self.timer = threading.Timer(delay, lambda: os.kill(os.getpid(), signal.SIGINT))

    def __enter__(self):
        self.t0 = time.perf_counter()
        self.timer.start()
        return self

    def __exit__(self, *exc):
        self.timer.cancel()
        self.elapsed = time.perf_counter() - self.t0
        return False


@pytest.fixture
def default_sigint():
    """The tests need Python's default SIGINT handler (KeyboardInterrupt)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def test_ctrl_c_stops_a_dfn_run_and_keeps_the_rows(default_sigint):
    """200,000 one-second segments (about 20 s) stop within a second of SIGINT; the partial result
    is consistent: rows up to t_reached, the last step marked 'interrupted'."""
    model = DFN(options=DFNOptions(mesh=COARSE))
    with pytest.raises(Interrupted) as e, _SigintAfter() as w:
        simulate(model, Profile(np.tile([1.0, -1.0], 100_000), 1.0), soc0=0.5)
    assert isinstance(e.value, KeyboardInterrupt)
    assert w.elapsed < 1.5
    res = e.value.partial
    assert res.termination == ["interrupted"]
    assert res.time_s[-1] == e.value.t_reached > 0
    assert np.all(np.diff(res.time_s) > 0) and np.all(np.isfinite(res.voltage_V))
    # the rows are the run's own: replaying the finished segments gives the same voltages
    n = int(e.value.t_reached)
    again = simulate(model, Profile(np.tile([1.0, -1.0], 100_000)[:n], 1.0), soc0=0.5)
    np.testing.assert_allclose(again.voltage_V[-1], res.voltage_V[-1], rtol=1e-9)


def test_ctrl_c_stops_the_ddp_and_keeps_the_finished_steps(default_sigint):
    """The recursion itself (tables built before the signal is armed, so it lands in the kernel)."""
    from battctl.bench.case_ddp import _setup

    K = 20_000
    inp = _setup(steps=K)        # 501^2 states, about 80 s of recursion
    steps = np.zeros(K, dtype=np.int32)
    with pytest.raises(Interrupted) as e, _SigintAfter() as w:
        _core.ddp_backward(inp["problem"], steps, None, inp["terminal"], 1)
    assert w.elapsed < 1.5
    k = int(e.value.t_reached)
    v_k, pol = e.value.partial
    assert 0 < k < K and pol.shape[0] == K - k
    # V_k is the value of steps k .. K-1: the recursion over that tail alone gives it exactly
    v_tail, pol_tail = _core.ddp_backward(inp["problem"], steps[k:], None, inp["terminal"], 1)
    np.testing.assert_array_equal(v_tail, v_k)
    np.testing.assert_array_equal(pol_tail, pol)


def test_ctrl_c_stops_the_cycle_sampler(default_sigint):
    """A chain that never stops, 10^9 steps per path: the kernel polls every 65,536 steps."""
    import battctl.cycles as bc
    from battctl.cycles.sample import simulate as mc

    chain = bc.fit_markov_chain()
    with pytest.raises(Interrupted) as e, _SigintAfter() as w:
        mc(chain, 4, 1, 10 ** 9, terminate=False)
    assert w.elapsed < 1.5
    assert np.array_equal(e.value.partial, np.zeros(4, dtype=np.int64))   # no path finished


def test_interrupted_pickles_with_its_partial():
    import pickle

    e = pickle.loads(pickle.dumps(Interrupted("stopped", 3.0, np.arange(3))))
    assert isinstance(e, KeyboardInterrupt) and e.t_reached == 3.0 and np.array_equal(e.partial, np.arange(3))


def test_ctrl_c_stops_the_admissible_set_build(default_sigint):
    """The thesis's grid (160,000 states x 400 controls, about 3 s on one core) stops within a second."""
    import battctl
    from battctl.vehicle import Powertrain
    from battctl.vehicle.admissible import build_admissible, default_control_grid, default_state_grid

    pt = Powertrain()
    old = battctl.get_num_threads()
    battctl.set_num_threads(1)
    try:
        with pytest.raises(Interrupted) as e, _SigintAfter(0.2) as w:
            build_admissible(pt, default_state_grid(pt, 20), default_control_grid(pt, 20))
    finally:
        battctl.set_num_threads(old)
    assert w.elapsed < 1.2 and "interrupted" in str(e.value)


def test_ctrl_c_stops_policy_evaluation_with_the_last_iterate(default_sigint):
    from battctl.dp import SDPSolver
    from battctl.dp.synthetic import synthetic_problem

    d = synthetic_problem((12, 12, 12, 12), (10, 10), density=0.3, seed=0)
    s = SDPSolver(*d["axes"], d["indptr"], d["controls"], d["next_state"], d["P"], d["p_off"])
    J0, pair = s._improve(d["stage_cost"], np.zeros(s.n_states), np.empty(s.n_states, dtype=np.int32))
    one, _, _ = s._evaluate(d["stage_cost"], pair, J0, 1, 0.0)            # one sweep, for comparison
    with pytest.raises(Interrupted) as e, _SigintAfter() as w:
        s._evaluate(d["stage_cost"], pair, J0, 10 ** 8, 0.0)               # about 2,000 sweeps a second
    assert w.elapsed < 1.5
    J = e.value.partial
    assert J.shape == J0.shape and np.all(np.isfinite(J))
    # an iterate past the first sweep: costs grow monotonically from J0 = T J (non-negative stage costs)
    assert np.all(J >= one - 1e-9 * np.abs(one)) and np.any(J > one)


# ---------------------------------------------------------------- solver failure: consistent partials
@pytest.mark.parametrize("kw, check", [
    (dict(current_A=4.6), lambda p: p.current_A == 4.6),
    (dict(voltage_V=3.0), lambda p: p.voltage_V == pytest.approx(3.0, abs=1e-9)),
    (dict(power_W=10.0), lambda p: p.voltage_V * p.current_A == pytest.approx(10.0, rel=1e-6)),
])
def test_forced_step_budget_failure_keeps_a_consistent_partial(kw, check):
    """max_steps = 3 per segment (and no IDA fallback) forces a SolverError a few ms into a 600-s step; the
    partial is the state at t_reached under the requested input, not a value in between."""
    from battctl import SolverError

    model = DFN(options=DFNOptions(mesh=COARSE, max_steps=3, fallback="raise"))
    with pytest.raises(SolverError, match="step") as e:
        model.simulator(0.5).step(600.0, **kw)
    p = e.value.partial
    assert 0 < e.value.t_reached < 600.0 and p.t_s == e.value.t_reached
    assert check(p)


def test_forced_failure_in_simulate_keeps_every_finished_step():
    from battctl import SolverError

    ok = DFN(options=DFNOptions(mesh=COARSE))
    tight = DFN(options=DFNOptions(mesh=COARSE, max_steps=3, fallback="raise"))
    steps = [CC(2.3, duration_s=30.0), CC(4.6, duration_s=600.0)]
    with pytest.raises(SolverError) as e:
        simulate(tight, steps, soc0=0.5, initial=ok.simulator(0.5).snapshot())
    p = e.value.partial
    assert p.termination[-1] == "solver_error" and p.time_s[-1] == e.value.t_reached
    assert set(np.unique(p.current_A)) <= {2.3, 4.6}          # applied currents only, nothing in between


def test_snapshot_from_another_model_is_refused():
    a = DFN(options=DFNOptions(mesh=COARSE)).simulator(0.5)
    b = DFN(options=DFNOptions(mesh=Mesh(5, 4, 6, 6, 6))).simulator(0.5)
    before = b.snapshot()
    with pytest.raises(ValueError, match="snap.state"):
        b.restore(a.snapshot())
    assert b.t_s == before.t_s and np.array_equal(b.state, before.state)
