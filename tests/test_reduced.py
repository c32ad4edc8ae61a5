"""ECM identified from the DFN (Fig. 2.10) and the DFN-derived battery feasibility table (Section 3.1.2)."""
from __future__ import annotations

import numpy as np
import pytest

from battctl.cell import DFN, DFNOptions, Mesh, Profile, simulate
from battctl.cell.identify import ECMOptions, default_ecm, identify_ecm

OCV_DIR = "cells/a123_anr26650_plett_esctoolbox/ocv_25C"


@pytest.fixture(scope="module")
def ecm():
    return default_ecm()


def _measured_ocv(folder, z):
    """Pseudo-OCV of the measured cell: mean of its C/30 discharge (S1) and charge (S3) curves, each
    with SOC from its own charge throughput (validation reference only; never shipped)."""
    import pandas as pd

    d = pd.read_csv(folder / "A123_OCV_P25_S1.csv")
    c = pd.read_csv(folder / "A123_OCV_P25_S3.csv")
    d, c = d[d.Step_Index == 2], c[c.Step_Index == 2]
    qd, qc = d["Discharge_Capacity(Ah)"].to_numpy(), c["Charge_Capacity(Ah)"].to_numpy()
    zd, zc = 1.0 - qd / qd[-1], qc / qc[-1]
    vd = np.interp(z, zd[::-1], d["Voltage(V)"].to_numpy()[::-1])
    vc = np.interp(z, zc, c["Voltage(V)"].to_numpy())
    return 0.5 * (vd + vc)


def test_identified_ocv_against_measured_c30_ocv(ecm, shared_data):
    folder = shared_data / OCV_DIR
    if not folder.is_dir():
        pytest.skip("A123 OCV reference data absent")
    z = np.linspace(0.05, 0.95, 91)
    err = ecm.ocv(z) - _measured_ocv(folder, z)
    rms = float(np.sqrt(np.mean(err ** 2)))
    print(f"identified OCV vs measured C/30 OCV (SOC 0.05-0.95): RMS {1e3 * rms:.1f} mV, max {1e3 * abs(err).max():.1f} mV")
    assert rms < 0.050          # measured: 33 mV (Table 2.1 parameters were not fitted to this cell)


def test_identified_ocv_is_the_dfn_equilibrium(ecm):
    # the averaged slow curves agree with the DFN's own equilibrium OCV inside the window
    z = ecm.soc[(ecm.soc > 0.04) & (ecm.soc < 0.96)]
    ocv = DFN().ocv(z)
    assert np.max(np.abs(ecm.ocv(z) - ocv)) < 1e-3
    assert (np.diff(ecm.ocv_V) > 0).all()
    assert (ecm.r_discharge_ohm > 0).all() and (ecm.r_charge_ohm > 0).all()


def test_resistance_rises_towards_the_window_ends(ecm):
    r = ecm.r_discharge_ohm
    mid = r[np.argmin(np.abs(ecm.soc - 0.5))]
    assert r[1] > mid and r[-2] > mid          # Fig. 2.10: R grows at the SOC extremes


def test_ecm_voltage_against_dfn_on_a_drive_cycle(ecm):
    from battctl.cycles.roadload import power_demand_W
    from battctl.cycles.standard import load_cycle

    cyc = load_cycle("udds")
    v = cyc.speed_m_s
    p_cell = power_demand_W(v, np.gradient(v)) / 660.0           # 5-kWh pack, 660 cells, all-electric
    i = np.clip(p_cell / 3.25, -5 * 2.3, 5 * 2.3)
    res = simulate(DFN(), Profile(i, 1.0), soc0=0.7)
    z = 0.7 - np.cumsum(i) / 3600.0 / ecm.capacity_Ah
    v_ecm = ecm.terminal_voltage(z, i)
    err = v_ecm - res.voltage_V[1:]
    rms = float(np.sqrt(np.mean(err ** 2)))
    print(f"ECM vs DFN terminal voltage on UDDS (1370 s, |I| <= 5C): RMS {1e3 * rms:.1f} mV")
    assert rms < 0.035          # measured: about 22 mV over the whole UDDS
    assert abs(z[-1] - res.soc[-1]) < 1e-3   # coulomb counting agrees with the DFN's SOC


def test_ecm_cache_hit_and_miss(tmp_path, monkeypatch):
    monkeypatch.setenv("BATTCTL_CACHE", str(tmp_path))
    opt = ECMOptions(dfn=DFNOptions(mesh=Mesh(5, 3, 5, 5, 5), rtol=1e-5))
    s = np.linspace(0.1, 0.9, 5)
    a = identify_ecm(s, options=opt, executor="serial")
    b = identify_ecm(s, options=opt, executor="serial")
    np.testing.assert_array_equal(a.ocv_V, b.ocv_V)
    np.testing.assert_array_equal(a.r_charge_ohm, b.r_charge_ohm)
    assert len(list((tmp_path / "cell_ecm").iterdir())) == 1
    c = identify_ecm(s, options=ECMOptions(dfn=opt.dfn, pulse_c_rate=2.0), executor="serial")
    assert len(list((tmp_path / "cell_ecm").iterdir())) == 2
    assert not np.array_equal(c.r_discharge_ohm, a.r_discharge_ohm)
    a.save(tmp_path / "e.npz", {"note": "roundtrip"})
    from battctl.cell.ecm import CellECM

    back = CellECM.load(tmp_path / "e.npz")
    np.testing.assert_array_equal(back.ocv_V, a.ocv_V)
    assert back.source == a.source and back.capacity_Ah == a.capacity_Ah


def test_ecm_bad_input():
    with pytest.raises(ValueError, match="ocv_c_divisor"):
        ECMOptions(ocv_c_divisor=2.0)
    with pytest.raises(ValueError, match="soc"):
        identify_ecm([0.5, 1.2], use_cache=False, executor="serial")
    with pytest.raises(TypeError, match="options"):
        identify_ecm(options={"pulse_s": 1.0})


# ---- DFN feasibility table ------------------------------------------------------------------

@pytest.fixture(scope="module")
def feas(tmp_path_factory):
    from battctl.vehicle.dfn_feasibility import build_dfn_feasibility

    mp = pytest.MonkeyPatch()
    mp.setenv("BATTCTL_CACHE", str(tmp_path_factory.mktemp("feas")))
    out = build_dfn_feasibility(np.linspace(0.1, 0.9, 5), np.linspace(-300.0, 300.0, 13),
                                dfn=DFNOptions(mesh=Mesh(5, 3, 5, 5, 5), rtol=1e-5), executor="serial",
                                return_reasons=True,
                                shortcut=False)
    yield out
    mp.undo()


def test_dfn_feasibility_physics(feas):
    F, why = feas
    assert F.source.startswith("DFN")
    p = F.power_grid_W
    assert F.feasible[:, p == 0].all()                        # rest is always feasible
    # feasible powers form an interval around 0 at every SOC (more power is never easier)
    for row in F.feasible:
        idx = np.flatnonzero(row)
        assert (np.diff(idx) == 1).all()
    # infeasible charge powers fail on the 10 A charge limit or the 3.6 V cut-off, and discharge on 70 A / 2 V
    assert set(np.unique(why[~F.feasible])) <= {1, 2, 3}
    assert (~F.feasible[:, p <= -100]).all() and F.feasible[:, (p > 0) & (p <= 100)].all()


def test_dfn_feasibility_shortcut_gives_the_full_table(feas, tmp_path, monkeypatch):
    from battctl.vehicle.dfn_feasibility import build_dfn_feasibility

    monkeypatch.setenv("BATTCTL_CACHE", str(tmp_path))
    F, why = feas
    G, why_g = build_dfn_feasibility(F.soc_grid, F.power_grid_W, dfn=DFNOptions(mesh=Mesh(5, 3, 5, 5, 5), rtol=1e-5),
                                     executor="serial", return_reasons=True)
    np.testing.assert_array_equal(G.feasible, F.feasible)
    assert (why_g == 4).any() and np.array_equal(why_g[why_g != 4], why[why_g != 4])


def test_admissible_pipeline_runs_with_the_dfn_table(feas):
    from battctl.vehicle.admissible import BatteryFeasibility, build_admissible, default_control_grid, \
        default_state_grid
    from battctl.vehicle.powersplit import Powertrain

    F, _ = feas
    pt = Powertrain()
    sa, ca = default_state_grid(pt, 7), default_control_grid(pt, 9)
    sa["soc"] = np.linspace(0.25, 0.85, 7)
    A = build_admissible(pt, sa, ca, feasibility=F)
    interim = build_admissible(pt, sa, ca, feasibility=BatteryFeasibility.from_pack(pt.pack, F.soc_grid,
                                                                                   F.power_grid_W))
    print(f"control space removed: DFN table {100 * A.removed_fraction:.1f} %, "
          f"interim ECM table {100 * interim.removed_fraction:.1f} %")
    from battctl.slow.powersplit import grid_admissible
    from battctl.vehicle import constraints as C
    from battctl.vehicle.admissible import AXES, flatten_grid

    # the pairs the DFN table admits are the brute-force twin's with that table, state by state
    ref = grid_admissible(pt, flatten_grid([sa[k] for k in AXES]), flatten_grid(list(ca.values())), C.TABLE_MASK, F)
    np.testing.assert_array_equal(A.counts, ref.sum(axis=1))
    assert A.removed_fraction == pytest.approx(1.0 - ref.mean(), abs=1e-15)

    cell_p = A.battery_power_W / pt.pack.n_cells
    soc_of_state = flatten_grid([sa[k] for k in AXES])[:, AXES.index("soc")]
    soc_of_pair = np.repeat(soc_of_state, np.diff(A.indptr))
    assert F.lookup(soc_of_pair, cell_p).all()               # every admitted pair passes the DFN table
    assert np.all(np.abs(cell_p) <= 300.0 + 1e-9)            # nothing outside the table is admitted


def test_shipped_dfn_feasibility_table_is_current():
    from battctl.vehicle.dfn_feasibility import _default_key, _shipped_path, default_dfn_feasibility

    if not _shipped_path().exists():
        pytest.skip("no shipped DFN feasibility table")
    from battctl import cache

    assert cache.load(_shipped_path())[1]["cache_key"] == _default_key()
    F, why = default_dfn_feasibility(return_reasons=True)
    assert F.source.startswith("DFN") and F.feasible.shape == (101, 241)
    assert np.array_equal(F.feasible, why == 0)
    p = F.power_grid_W
    assert F.feasible[:, p == 0].all() and not F.feasible[:, p >= 400].any()


@pytest.mark.slow
def test_thesis_size_admissible_sets_with_the_dfn_table():
    """20^4 states x 20^2 controls (thesis Fig. 3.13: 86 % of the control space removed)."""
    from battctl.vehicle.admissible import BatteryFeasibility, build_admissible
    from battctl.vehicle.dfn_feasibility import default_dfn_feasibility
    from battctl.vehicle.powersplit import Powertrain

    pt = Powertrain()
    A = build_admissible(pt, feasibility=default_dfn_feasibility())
    B = build_admissible(pt, feasibility=BatteryFeasibility.from_pack(pt.pack))
    print(f"removed: DFN table {100 * A.removed_fraction:.1f} %, interim ECM table {100 * B.removed_fraction:.1f} %")
    assert 0.5 < A.removed_fraction < 0.99
