"""Drive-cycle package data, the loader API and bad-input handling."""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

import battctl.cycles as bc
from battctl.cycles.trace import MPH


SHIPPED = ["udds", "hwfet", "us06", "nedc", "ftp75", "sc03", "la92"]


@pytest.mark.parametrize("name", SHIPPED)
def test_cycle_matches_shared_reference(name, shared_data, monkeypatch):
    """Duration and distance agree with the independently obtained reference files."""
    monkeypatch.delenv(bc.standard.ENV_VAR, raising=False)
    stats_path = shared_data / "cycles" / "cycle_stats.json"
    if not stats_path.is_file():
        pytest.skip("shared/data/cycles/cycle_stats.json absent")
    ref = json.loads(stats_path.read_text())[name]
    c = bc.load_cycle(name)
    assert c.duration_s == ref["duration_s"]
    assert len(c) == ref["rows"]
    # NEDC is rebuilt from the regulation's breakpoints (ramps start 1 s later than in the reference
    # file): 11.028 vs 11.022 km; the others come from the same public schedule (rounding only).
    tol = 0.001 if name == "nedc" else 1e-4
    assert c.total_distance_m / 1000 == pytest.approx(ref["distance_km"], rel=tol)
    assert c.speed_m_s.max() * 3.6 == pytest.approx(ref["vmax_kmh"], abs=0.05)


def test_user_folder_reads_shared_csvs(shared_data, monkeypatch):
    """The CSV reader + env var: the shared SC03/LA92 files load and give their published stats."""
    folder = shared_data / "cycles"
    monkeypatch.setenv(bc.standard.ENV_VAR, str(folder))
    ref = json.loads((folder / "cycle_stats.json").read_text())
    for name in ("sc03", "la92"):
        c = bc.load_cycle(name)
        assert c.duration_s == ref[name]["duration_s"]
        assert c.total_distance_m / 1000 == pytest.approx(ref[name]["distance_km"], rel=1e-4)
    assert {"sc03", "la92", "udds"} <= set(bc.available_cycles())


def test_shipped_cycles_are_physical():
    for name in SHIPPED:
        c = bc.load_cycle(name)
        assert c.dt_s == 1.0 and c.time_s[0] == 0.0
        assert np.all(np.diff(c.time_s) == 1.0)
        assert c.speed_m_s.min() == 0.0 and c.speed_m_s[0] == 0.0 and c.speed_m_s[-1] == 0.0
        assert np.abs(c.acceleration_m_s2).max() < 4.0          # US06 peaks at 3.76 m/s^2


def test_epa_published_distances():
    """EPA's published schedule lengths (7.45, 10.26, 8.01, 11.04 mi) and NEDC's 11.03 km."""
    for name, miles in (("udds", 7.45), ("hwfet", 10.26), ("us06", 8.01), ("ftp75", 11.04)):
        assert bc.load_cycle(name).total_distance_m / 1609.344 == pytest.approx(miles, abs=0.006)
    # SC03 and LA92: EPA publishes 3.6 and 9.8 mi (one decimal), 596 s and 1435 s of driving
    for name, miles, last_move_s in (("sc03", 3.6, 596), ("la92", 9.8, 1435)):
        c = bc.load_cycle(name)
        assert c.total_distance_m / 1609.344 == pytest.approx(miles, abs=0.05)
        assert c.time_s[np.flatnonzero(c.speed_m_s > 0)[-1]] <= last_move_s
    assert bc.load_cycle("nedc").total_distance_m == pytest.approx(11030, abs=5)


def test_repeat_and_concatenation_add_up():
    u = bc.load_cycle("ftp72")
    assert u.name == "udds"
    two = u.repeat(2)
    assert two.duration_s == 2 * u.duration_s and len(two) == 2 * len(u) - 1
    assert two.total_distance_m == pytest.approx(2 * u.total_distance_m, rel=1e-12)
    us06x3 = bc.load_cycle("us06").repeat(3)
    assert us06x3.total_distance_m == pytest.approx(3 * bc.load_cycle("us06").total_distance_m)
    mixed = bc.concatenate([u, bc.load_cycle("hwfet")])
    assert mixed.duration_s == u.duration_s + 765
    # a cycle not ending at the next one's start speed is placed one step later
    a = bc.make_cycle([0, 1, 2], [0, 1, 2], "ramp")
    b = bc.make_cycle([0, 1], [0, 0], "rest")
    ab = a + b
    assert len(ab) == 5 and ab.speed_m_s.tolist() == [0, 1, 2, 0, 0]


def test_ftp75_is_udds_plus_bag1():
    u, f = bc.load_cycle("udds"), bc.load_cycle("ftp75")
    assert np.array_equal(f.speed_m_s[:len(u)], u.speed_m_s)
    assert np.array_equal(f.speed_m_s[len(u):], u.speed_m_s[1:506])


def test_kinematics_are_consistent():
    c = bc.load_cycle("us06")
    a = c.acceleration_m_s2
    # forward-Euler speed update reproduces the trace exactly: v_{k+1} = v_k + a_k dt
    assert np.allclose(c.speed_m_s[0] + np.concatenate([[0], np.cumsum(a[:-1])]), c.speed_m_s, atol=1e-9)
    assert c.distance_m[-1] == pytest.approx(np.trapezoid(c.speed_m_s, c.time_s))
    assert np.all(np.diff(c.distance_m) >= 0)


def test_power_demand_eq_2_44():
    road = bc.RoadLoad()
    v = np.array([0.0, 10.0, 20.0, 20.0])
    a = np.array([1.0, 0.0, 0.0, -1.0])
    p = bc.power_demand_W(v, a, road)
    assert p[0] == 0.0                                            # at rest, no power
    cruise = 0.5 * 1.2 * 0.3 * 1.746 * 20 ** 3 + 0.009 * 1471 * 9.81 * 20
    assert p[2] == pytest.approx(cruise)
    assert p[2] / 20 == pytest.approx(road.force_N(20.0))        # (2.44) = v x (2.36) at a = 0
    assert p[3] == pytest.approx(cruise - 1471 * 20)
    heavy = bc.RoadLoad(mass_kg=2000.0)
    assert bc.power_demand_W(10.0, 1.0, heavy) > bc.power_demand_W(10.0, 1.0, road)
    with pytest.raises(ValueError, match="mass_kg"):
        bc.RoadLoad(mass_kg=-1)
    with pytest.raises(TypeError, match="road"):
        bc.power_demand_W(v, a, road="prius")
    with pytest.raises(ValueError, match="speed_m_s"):
        bc.power_demand_W([-1.0], [0.0])


def test_energy_balance_over_a_cycle():
    """Inertial power integrates to the change of kinetic energy (zero over a closed cycle)."""
    c = bc.load_cycle("udds")
    v, a = c.speed_m_s, c.acceleration_m_s2
    m = 1471.0
    inertial = m * a * v
    # forward differences: sum m a_k v_k dt = sum m v_k (v_{k+1}-v_k), and the kinetic energy
    # change is sum m (v_{k+1}^2 - v_k^2)/2; their difference is the sum of m (dv)^2 / 2 >= 0
    ke = 0.5 * m * (v[-1] ** 2 - v[0] ** 2)
    assert ke == 0.0
    assert inertial.sum() == pytest.approx(-0.5 * m * np.sum(np.diff(v) ** 2))


# ---------------------------------------------------------------- bad input
def test_resampling_non_uniform_time_stamps():
    t = np.array([0.0, 0.5, 2.0, 3.0, 4.0])
    v = 2.0 * t
    c = bc.make_cycle(t, v)
    assert c.time_s.tolist() == [0, 1, 2, 3, 4] and np.allclose(c.speed_m_s, 2 * c.time_s)


def test_gaps_and_nan():
    c = bc.make_cycle([0, 1, 2, 3, 4], [0, 1, np.nan, 3, 4])       # NaN bridged (gap 2 s)
    assert np.allclose(c.speed_m_s, [0, 1, 2, 3, 4])
    with pytest.raises(ValueError, match="gap of 10 s"):
        bc.make_cycle([0, 1, 11, 12], [0, 1, 1, 0])
    with pytest.raises(ValueError, match="gap"):
        bc.make_cycle(np.arange(20.0), np.r_[0.0, [np.nan] * 10, np.zeros(9)])
    with pytest.raises(ValueError, match="time_s"):
        bc.make_cycle([0, np.nan, 2], [0, 1, 0])
    with pytest.raises(ValueError, match="speed_m_s"):
        bc.make_cycle([0, 1, 2], [0, np.inf, 0])
    with pytest.raises(ValueError, match="fewer than two valid"):
        bc.make_cycle([0, 1, 2], [np.nan, np.nan, 1.0])


def test_negative_speeds_and_time_order():
    c = bc.make_cycle([0, 1, 2], [0, -0.005, 0])                   # rounding: clipped
    assert c.speed_m_s.min() == 0.0
    with pytest.raises(ValueError, match="negative speed"):
        bc.make_cycle([0, 1, 2], [0, -1.0, 0])
    with pytest.raises(ValueError, match="decrease"):
        bc.make_cycle([0, 2, 1], [0, 1, 0])
    c = bc.make_cycle([0, 1, 1, 2], [0, 1, 1, 0])                  # exact duplicate dropped
    assert len(c) == 3
    with pytest.raises(ValueError, match="repeated time stamp"):
        bc.make_cycle([0, 1, 1, 2], [0, 1, 2, 0])
    with pytest.raises(ValueError, match="speed_m_s: expected shape"):
        bc.make_cycle([0, 1, 2], [0, 1])
    with pytest.raises(TypeError, match="speed_m_s"):
        bc.make_cycle([0, 1], ["a", "b"])


def test_inputs_not_mutated():
    t = np.array([0.0, 0.5, 2.0])
    v = np.array([0.0, -0.001, 1.0])
    bc.make_cycle(t, v)
    assert v[1] == -0.001 and t[1] == 0.5


def test_csv_reader(tmp_path, monkeypatch):
    p = tmp_path / "mine.csv"
    p.write_text("time_s,speed_mph\n0,0\n1,10\n2,20\n3,0\n")
    c = bc.read_cycle_csv(p)
    assert c.name == "mine" and c.speed_m_s[2] == pytest.approx(20 * MPH)
    monkeypatch.setenv(bc.standard.ENV_VAR, str(tmp_path))
    assert bc.load_cycle("mine").speed_m_s[1] == pytest.approx(10 * MPH)
    bad = tmp_path / "bad.csv"
    bad.write_text("t,v\n0,0\n")
    with pytest.raises(ValueError, match="time_s"):
        bc.read_cycle_csv(bad)
    bad.write_text("time_s,velocity\n0,0\n")
    with pytest.raises(ValueError, match="speed_m_s"):
        bc.read_cycle_csv(bad)
    bad.write_text("time_s,speed_m_s\n0,0\nx,1\n2,0\n")
    with pytest.raises(ValueError, match="row 3"):
        bc.read_cycle_csv(bad)
    with pytest.raises(FileNotFoundError, match="path"):
        bc.read_cycle_csv(tmp_path / "none.csv")


def test_loader_errors(tmp_path, monkeypatch):
    monkeypatch.delenv(bc.standard.ENV_VAR, raising=False)
    with pytest.raises(FileNotFoundError, match="BATTCTL_CYCLES_DIR"):
        bc.load_cycle("wltc3b")
    with pytest.raises(FileNotFoundError, match="folder"):
        bc.load_cycle("udds", folder=tmp_path / "missing")
    with pytest.raises(TypeError, match="name"):
        bc.load_cycle(3)
    with pytest.raises(ValueError, match="n"):
        bc.load_cycle("udds").repeat(0)
    monkeypatch.setenv(bc.standard.ENV_VAR, str(tmp_path / "nope"))
    with pytest.raises(FileNotFoundError, match="BATTCTL_CYCLES_DIR"):
        bc.load_cycle("udds")


def test_an_empty_csv_is_a_clear_error_naming_the_file(tmp_path):
    from battctl.cycles.trace import read_cycle_csv

    p = tmp_path / "empty.csv"
    p.write_text("")
    with pytest.raises(ValueError, match="path: empty.csv is empty"):
        read_cycle_csv(p)
