"""Bad input to the SDP solver is reported before the solve, naming the argument or the state."""
from __future__ import annotations

import numpy as np
import pytest

from battctl import _core
from battctl.dp import SDPOptions, SDPSolver
from battctl.dp.synthetic import synthetic_problem
from battctl.slow import sdp as slow


@pytest.fixture
def d():
    return synthetic_problem((3, 4, 3, 3), (3, 3), density=0.4, seed=0)


def build(d, **kw):
    args = dict(d)
    args.update(kw)
    extra = {k: args.pop(k) for k in ("chain_v", "chain_a", "n_controls") if k in args}
    return SDPSolver(*args["axes"], args["indptr"], args["controls"], args["next_state"], args["P"],
                     args["p_off"], **extra)


def test_nan_stage_cost_names_the_pair_and_state(d):
    solver = build(d)
    g = d["stage_cost"].copy()
    g[5] = np.nan
    with pytest.raises(ValueError, match=r"stage_cost: 1 non-finite.*pair 5 .*state \d+ \("):
        solver.solve(g)
    with pytest.raises(ValueError, match="stage_cost: expected"):
        solver.solve(g[:-1])


def test_state_without_admissible_control_is_named_with_coordinates(d):
    counts = np.diff(d["indptr"])
    s = 7
    keep = np.ones(len(d["controls"]), bool)
    keep[d["indptr"][s]:d["indptr"][s + 1]] = False
    counts[s] = 0
    indptr = np.concatenate([[0], np.cumsum(counts)])
    with pytest.raises(ValueError, match=r"no admissible control, first state 7 \(0, 0, 2, 1\) \(omega_e=0, v=0"):
        build(d, indptr=indptr, controls=d["controls"][keep], next_state=d["next_state"][keep])


def test_chain_without_path_to_vehicle_off_is_ill_posed(d):
    P = d["P"] / d["P"].sum(-1, keepdims=True)
    with pytest.raises(ValueError, match="ill-posed: vehicle-off cannot be reached from 108 state"):
        build(d, P=P, p_off=np.zeros_like(d["p_off"]))


def test_states_that_never_slow_down_are_found_like_the_reference(d):
    ns = d["next_state"].copy()
    s_of = np.repeat(np.arange(108), np.diff(d["indptr"]))
    top = np.unravel_index(s_of, (3, 4, 3, 3))[1] == 3
    ns[top, 1] = d["axes"][1][-1]          # at top speed the car stays at top speed
    prob = slow.SlowProblem(d["axes"], d["indptr"], d["controls"], ns, d["P"], d["p_off"])
    ref = slow.reachable(prob)
    assert 0 < (~ref).sum() < 108
    with pytest.raises(ValueError, match=f"from {(~ref).sum()} state"):
        build(d, next_state=ns)
    # the C search agrees with the reference state by state
    solver_base, t, _ = _core.sdp_locate(tuple(d["axes"][:3]), ns, 1)
    reach = _core.sdp_reachable(_core.sdp_problem(tuple(d["axes"][:3]), 3, d["indptr"], d["controls"], solver_base, t,
                                                  d["P"], d["p_off"], 0.0, None))
    np.testing.assert_array_equal(reach.astype(bool), ref)


def test_reachability_agrees_with_the_reference_on_random_structures():
    for seed in range(4):
        d = synthetic_problem((4, 5, 3, 3), (3, 3), density=0.3, seed=seed)
        prob = slow.SlowProblem(d["axes"], d["indptr"], d["controls"], d["next_state"], d["P"], d["p_off"])
        base, t, _ = _core.sdp_locate(tuple(d["axes"][:3]), d["next_state"], 2)
        reach = _core.sdp_reachable(_core.sdp_problem(tuple(d["axes"][:3]), 3, d["indptr"], d["controls"], base, t,
                                                      d["P"], d["p_off"], 0.0, None))
        np.testing.assert_array_equal(reach.astype(bool), slow.reachable(prob))


def test_chain_grids_must_equal_the_sdp_axes(d):
    build(d, chain_v=d["axes"][1], chain_a=d["axes"][3])
    with pytest.raises(ValueError, match="chain_v: .*must equal the SDP's v axis.*does not cover"):
        build(d, chain_v=d["axes"][1] * 0.5)
    with pytest.raises(ValueError, match="chain_a"):
        build(d, chain_a=np.linspace(-1, 1, 5))
    with pytest.raises(ValueError, match=r"P: shape \(4, 3, 2\) .*expected \(4, 3, 3\)"):
        build(d, P=d["P"][:, :, :2])


def test_probabilities_must_sum_to_one(d):
    P = d["P"].copy()
    P[2, 1, 0] += 0.01
    with pytest.raises(ValueError, match=r"at \(iv=2, ia=1\)"):
        build(d, P=P)
    with pytest.raises(ValueError, match="P/p_off: probabilities must be >= 0"):
        build(d, P=-d["P"])


def test_structure_arguments(d):
    with pytest.raises(ValueError, match="indptr: expected 109 entries"):
        build(d, indptr=d["indptr"][:-1])
    with pytest.raises(TypeError, match="indptr: expected integers"):
        build(d, indptr=d["indptr"].astype(float))
    with pytest.raises(ValueError, match="controls: id 8 is not below n_controls=8"):
        build(d, n_controls=8)
    ns = d["next_state"].copy()
    ns[3, 2] = np.nan
    with pytest.raises(ValueError, match=r"next_state: non-finite value nan at index \(3, 2\)"):
        build(d, next_state=ns)
    with pytest.raises(ValueError, match="soc: must be strictly increasing"):
        build(d, axes=(d["axes"][0], d["axes"][1], d["axes"][2][::-1], d["axes"][3]))


def test_options_are_strict(d):
    with pytest.raises(TypeError):
        SDPOptions(tolerance=0.1)
    with pytest.raises(ValueError, match="method"):
        SDPOptions(method="pi")
    with pytest.raises(ValueError, match="max_eval_iter"):
        SDPOptions(max_eval_iter=-1)
    solver = build(d)
    with pytest.raises(TypeError, match="either options or keywords"):
        solver.solve(d["stage_cost"], SDPOptions(), cost_tol=0.1)


def test_glue_rejects_out_of_range_cells_and_policies(d):
    solver = build(d)
    base = solver.base.copy()
    base[0] = 10_000
    args = (solver.axes[:3], 3, solver.indptr, solver.controls)
    # the problem capsule checks every cell once, at construction
    with pytest.raises(ValueError, match="base: pair 0 has no cell"):
        _core.sdp_problem(*args, base, solver.t, solver.P, solver.p_off, 0.0, None)
    problem = _core.sdp_problem(*args, solver.base, solver.t, solver.P, solver.p_off, 0.0, None)
    pos = solver.indptr[:-1].copy()
    pos[4] = solver.indptr[4 + 1]
    with pytest.raises(ValueError, match="pos: pair .* is not admissible at state 4"):
        _core.sdp_evaluate(problem, d["stage_cost"], pos, np.zeros(108), 5, 0.0, 1)
    with pytest.raises(ValueError, match="J: 3 entries, expected 108"):
        _core.sdp_improve(problem, d["stage_cost"], np.zeros(3), 1)
    with pytest.raises(TypeError, match="problem: expected a battctl._core.sdp_problem capsule"):
        _core.sdp_improve(object(), d["stage_cost"], np.zeros(108), 1)


def test_from_sets_takes_the_producers_objects_and_checks_the_chain_grids(d):
    from types import SimpleNamespace

    adm = SimpleNamespace(state_axes=dict(zip(("omega_e", "v", "soc", "a"), d["axes"])), indptr=d["indptr"],
                          controls=d["controls"], next_state=d["next_state"], n_controls=9)
    chain = SimpleNamespace(speed_grid_m_s=d["axes"][1], accel_grid_m_s2=d["axes"][3], P=d["P"], p_off=d["p_off"])
    solver = SDPSolver.from_sets(adm, chain)
    ref = build(d)
    np.testing.assert_array_equal(solver.solve(d["stage_cost"]).policy, ref.solve(d["stage_cost"]).policy)
    coarse = SimpleNamespace(**{**vars(chain), "speed_grid_m_s": d["axes"][1][:-1]})
    with pytest.raises(ValueError, match="chain_v: the chain's grid"):
        SDPSolver.from_sets(adm, coarse)
