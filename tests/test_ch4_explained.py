"""Chapter 4's results explained: the curvature in current decides the switching pattern, the k_n
sensitivity, N-cell packs, and the hard terminal condition."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from battctl.aging.film_map import FilmMap
from battctl.cell.options import DFNOptions, Mesh
from battctl.switching import ch4, ncells
from battctl.switching.cases import cell_case, scaled_cell
from battctl.switching.curvature import current_curvature, relative_current_curvature, soc_curvature
from battctl.switching.ddp import DDPSolver, soc_grid
from battctl.switching.model import NM, SwitchedCells
from battctl.switching.sensitivity import kn_sensitivity, mean_curvature_pct

Q = ch4.Ch4Options.quick()
COARSE_DFN = DFNOptions(mesh=Mesh(6, 4, 6, 6, 6), integrator="ida")


@pytest.fixture(scope="module")
def cell():
    return ch4.default_cell()


@pytest.fixture(scope="module")
def fast_case():
    return cell_case(10.0)


def synthetic_map(kind: str) -> FilmMap:
    """Rest rate linear in SOC (no curvature in SOC), charge term convex (I^2) or concave (sqrt|I|)."""
    soc = np.linspace(0.0, 1.0, 41)
    cur = np.linspace(-11.5, 11.5, 41)
    z, i = np.meshgrid(soc, cur, indexing="ij")
    x = np.maximum(-i, 0.0) / 2.3
    g = x ** 2 if kind == "convex" else np.sqrt(x)
    return FilmMap(soc, cur, 1e-13 * (1.0 + z) * (1.0 + 2.0 * g))


@pytest.mark.parametrize("kind", ["convex", "concave"])
def test_curvature_in_current_decides_splitting_or_sequencing(cell, kind):
    """On a map whose only curvature is in current, concave -> the DDP sequences the cells (they part),
    convex -> it splits the current (they stay equal): the explanation, not only the code."""
    fmap = synthetic_map(kind)
    c = current_curvature(fmap, [0.2, 0.5, 0.8], [-2.3])
    assert np.all(c > 0) if kind == "convex" else np.all(c < 0)
    np.testing.assert_allclose(soc_curvature(fmap, [0.3, 0.5], 0.1), 0.0, atol=1e-25)  # linear in SOC
    pack = SwitchedCells(cell, fmap, dt_s=Q.dt_s, terminal="hard")
    i0 = ch4.pack_current(pack, Q)
    tr = DDPSolver(pack, soc_grid(Q.soc_step)).solve(i0).simulate(Q.soc0)
    np.testing.assert_allclose(tr.soc[-1], 0.95, atol=1e-4)
    gap = np.max(np.abs(tr.soc[:, 0] - tr.soc[:, 1]))
    charging = tr.config[tr.config != 0]
    if kind == "convex":
        assert gap < 1e-6 and np.all(charging == 3)
    else:
        # the current is sequenced: one cell at a time (the rest rate is linear in SOC, so which cell
        # and for how long is free; the cells' SOCs part while one charges)
        assert gap > 0.05 and np.mean(charging == 3) < 0.05


def test_default_map_is_convex_in_current_and_faster_kinetics_flatten_it(fast_case):
    """Table 2.1's k_n: C_I > 0 at every SOC (splitting wins); k_n x 10 lowers the relative curvature."""
    base = cell_case(1.0)
    z = np.linspace(0.05, 0.95, 19)
    assert np.all(current_curvature(base.film_map(), z, [-2.3]) > 0)
    r = base.film_map().rate
    ratio = r(z, np.full_like(z, -2.3)) / r(z, np.full_like(z, -1.15))
    assert np.all((ratio > 1.45) & (ratio < 1.9))         # r(1C) / r(0.5C), the 1.5-1.7 and its ends
    assert mean_curvature_pct(fast_case.film_map(), -2.3) < 0.5 * mean_curvature_pct(base.film_map(), -2.3)
    rel = relative_current_curvature(base.film_map(), [0.5], [-2.3])
    assert 0.0 < rel[0, 0] < 1.0
    assert fast_case.params.rate_constant_neg == pytest.approx(10 * base.params.rate_constant_neg)
    with pytest.raises(ValueError, match="k_n_scale"):
        scaled_cell(-1.0)
    with pytest.raises(ValueError, match="current_A"):
        current_curvature(base.film_map(), [0.5], [-100.0])


def test_faster_anode_kinetics_give_the_thesis_pattern(fast_case):
    """k_n x 10: the cells separate and are also charged together; DDP saves more than delaying alone;
    the discharge splits near SOC 0.6; every scheme ends at the target."""
    tab = ch4.table_4_1(Q, case=fast_case, full_model=False)
    assert tab.terminal_miss < 1e-4
    assert tab.max_soc_gap > 0.3
    assert 0.1 < tab.both_closed_fraction < 0.9
    red = tab.reduction_pct("control")
    assert 45.0 < red["ddp"] < 55.0
    assert tab.delay_share_pct < 99.0              # a part of the saving now comes from unequal charging
    dis = ch4.discharge_case(Q, case=fast_case)
    assert 0.5 < dis.split_soc() < 0.7
    assert dis.reduction_pct > 0.0
    # the heuristic never beats the DDP on the grid (a fixed schedule is bounded by the optimum there)
    sol = tab.solution
    solver = DDPSolver(sol.pack, sol.axes)
    idx = sol.nearest_index(Q.soc0)
    assert sol.value0[idx] <= solver.evaluate(sol.pack_current_A, tab.trajectories["heuristic"].config)[idx] + 1e-12


def test_rule_on_the_thesis_grid_ends_at_the_target(fast_case):
    """On Table 4.1's own grid (0.0014 SOC, 900 steps) the extracted rule labels the DDP grid, so it
    follows the optimum's final equalisation: every scheme ends within 1e-4 of SOC 0.95 (a 103-node
    labelling grid left it 2.3e-4 off) and the rule's film equals the DDP's."""
    tab = ch4.table_4_1(ch4.Ch4Options(progress=False), case=fast_case, full_model=False)
    assert tab.terminal_miss < 1e-4
    assert tab.rule.labels.shape == tuple(len(a) for a in tab.solution.axes)
    c = tab.control_ohm_m2
    assert c["heuristic"] == pytest.approx(c["ddp"], rel=1e-3)


def test_sensitivity_names_the_conditions(fast_case):
    sens = kn_sensitivity((1.0, 10.0), Q)
    r1, r10 = sens.rows
    assert r1.curvature_pct > r10.curvature_pct > 0.0
    assert not any(r1.thesis_structure().values())
    assert r10.thesis_structure() == {"switching pattern": True, "~50 % reduction": True, "split near 0.6": True}
    assert r1.delay_share_pct == pytest.approx(100.0, abs=0.5)
    assert "switching pattern: k_n x 10" in sens.conditions()
    assert max(r.terminal_miss for r in sens.rows) < 1e-4
    assert len(sens.as_dicts()) == 2


def test_three_cells_with_one_held_open_equal_two(cell):
    """N = 3 with cell 3 disabled and parked at the target: V3(z1, z2, 0.95) = V2(z1, z2) + its rest film."""
    o = ncells.NCellOptions(full_model=False)
    fmap = ch4.control_pack("dfn", cell=cell).film_map
    i0 = np.full(o.steps, -2.3)              # 1C of one cell, not exactly the ECM's capacity: nodes snap
    axes = soc_grid(o.soc_step)
    p2 = SwitchedCells(cell, fmap, n_cells=2, dt_s=o.dt_s, terminal="hard")
    p3 = SwitchedCells(cell, fmap, n_cells=3, dt_s=o.dt_s, terminal="hard", disabled=(2,))
    v2 = DDPSolver(p2, axes).solve(i0).value0
    v3 = DDPSolver(p3, axes).solve(i0).value0
    k = int(np.argmin(np.abs(axes - 0.95)))
    rest = o.steps * o.dt_s * float(fmap.rate(np.array([axes[k]]), np.zeros(1))[0]) * NM
    finite = np.isfinite(v2)
    assert finite.sum() > 100
    np.testing.assert_array_equal(np.isfinite(v3[:, :, k]), finite)
    np.testing.assert_allclose(v3[:, :, k][finite], v2[finite] + rest, rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="disabled"):
        SwitchedCells(cell, fmap, n_cells=2, disabled=(0, 1))
    with pytest.raises(ValueError, match="disabled"):
        SwitchedCells(cell, fmap, n_cells=2, disabled=(5,))


def test_n_cell_study_on_the_full_model(fast_case):
    """N = 2, 3 on the common 180-s grid, replayed on N DFN cells: the rule is never better than the
    DDP, both beat the standard charge on both models, and charge is conserved."""
    o = ncells.NCellOptions(dfn=COARSE_DFN, family=2)
    res = ncells.ncell_study((2, 3), o, case=fast_case)
    for r in res:
        rc, rf = r.reduction_pct("control"), r.reduction_pct("full")
        assert rc["ddp"] >= rc["heuristic"] - 1e-9
        assert rc["ddp"] >= rc["delayed"] - 1e-9
        assert rf["ddp"] > 30.0 and rf["heuristic"] > 30.0
        for s in ("standard", "ddp", "heuristic"):
            np.testing.assert_allclose(r.trajectories[s].soc[-1], 0.95, atol=1e-4)
        assert r.states == 41 ** r.n_cells
        assert abs(r.control_ohm_m2["ddp"] - r.full_ohm_m2["ddp"]) < 0.05 * r.full_ohm_m2["ddp"]
    # a bigger pack has more ways to spread the charge: the reduction does not fall with N
    assert res[1].reduction_pct()["ddp"] >= res[0].reduction_pct()["ddp"] - 0.2
    assert len(ncells.ncell_lines(res)) == 2 + len(res)
    with pytest.raises(ValueError, match="n_cells"):
        ncells.solve_n(5, o)
    with pytest.raises(ValueError, match="dt_s"):
        ncells.NCellOptions(dt_s=7.0)


def test_bad_terminal_and_case_arguments(cell):
    fmap = synthetic_map("convex")
    with pytest.raises(ValueError, match="terminal"):
        SwitchedCells(cell, fmap, terminal="firm")
    with pytest.raises(ValueError, match="terminal"):
        ch4.Ch4Options(terminal="firm")
    with pytest.raises(ValueError, match="cell"):
        ch4.control_pack("dfn", cell=cell, case=cell_case(1.0))
    hard = SwitchedCells(cell, fmap, terminal="hard")
    assert np.isinf(hard.terminal_cost(np.array([0.94, 0.95])))
    assert hard.terminal_cost(np.array([0.95, 0.95])) == 0.0
    soft = dataclasses.replace(hard, terminal="soft")
    assert soft.terminal_cost(np.array([0.94, 0.95])) == pytest.approx(1e3 * 1e-4)


def test_study_cli_writes_every_section(tmp_path, capsys):
    """``battctl study ch4 --quick --out DIR``: every section in the report, the JSON consistent with it,
    and the case chosen for the switching section is the first k_n factor that shows the pattern."""
    import json

    from battctl.cli import main

    assert main(["study", "ch4", "--quick", "--out", str(tmp_path), "--no-progress"]) == 0
    report = (tmp_path / "report.txt").read_text()
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["done"] and res["quick"]
    for head in ("Table 4.1, the thesis's cell", "The cause: curvature in current", "k_n sensitivity",
                 "Table 4.1, k_n x 10", "N cells, k_n x 1", "N cells, k_n x 10"):
        assert f"== {head}" in report, head
    assert (tmp_path / "curvature.png").stat().st_size > 0
    assert res["table_4_1"]["terminal_miss"] < 1e-4 and res["table_4_1_fast"]["terminal_miss"] < 1e-4
    rows = res["kn_sensitivity"]
    first = next(r["k_n_scale"] for r in rows if r["max_soc_gap"] > 0.1 and 5 <= r["both_closed_pct"] <= 95)
    assert first == 10.0
    assert res["table_4_1_fast"]["max_soc_gap"] == pytest.approx(
        next(r["max_soc_gap"] for r in rows if r["k_n_scale"] == first), abs=1e-9)
    # the thesis's cell keeps its cells together; the k_n x 10 pack separates them
    assert res["table_4_1"]["max_soc_gap"] < 0.01 < 0.3 < res["table_4_1_fast"]["max_soc_gap"]
    assert "written to" in capsys.readouterr().out
