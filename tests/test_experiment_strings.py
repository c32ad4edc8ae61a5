"""PyBaMM experiment strings (battctl/cell/pybamm_experiment.py) and CC.from_c_rate.

References: the numbers of each sentence worked by hand (1C = capacity_nominal_Ah amperes, minutes
and hours in seconds, C/50 as a current), and PyBaMM's own reading of the same sentences
(``pybamm.step.string``, ``pybamm.Experiment``) where PyBaMM is installed.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from battctl.cell import CC, CP, CV, DFN, DFNOptions, Mesh, Rest, parse_experiment, simulate
from battctl.params import A123_MOURA2011

CELL = A123_MOURA2011            # 2.3 Ah nominal


def parse_step(text, cell):
    """One sentence as one step."""
    (step,) = parse_experiment(text, cell)
    return step
Q = CELL.capacity_nominal_Ah

FORMS = [
    ("Discharge at 1C until 2.5 V", CC(Q, until_voltage_V=2.5)),
    ("Discharge at 2 A for 10 minutes", CC(2.0, duration_s=600.0)),
    ("Rest for 1 hour", Rest(3600.0)),
    ("Charge at 0.5C until 4.2 V", CC(-0.5 * Q, until_voltage_V=4.2)),
    ("Hold at 4.2 V until C/50", CV(4.2, until_current_A=Q / 50)),
    ("Discharge at 10 W until 3 V", CP(10.0, until_voltage_V=3.0)),
    ("Charge at 1C for 1 hour or until 3.6 V", CC(-Q, until_voltage_V=3.6, duration_s=3600.0)),
    ("Discharge at 500 mA for 30 seconds", CC(0.5, duration_s=30.0)),
    ("Discharge at C/3 for 90 min", CC(Q / 3, duration_s=5400.0)),
    ("Hold at 3600 mV until 50 mA", CV(3.6, until_current_A=0.05)),
    ("Hold at 3.6 V for 2 h", CV(3.6, duration_s=7200.0)),
    ("Charge at 3.6 V until C/20", CV(3.6, until_current_A=Q / 20)),
    ("Charge at 5 W for 100 s", CP(-5.0, duration_s=100.0)),
    ("Discharge at 1 C until < 2.5 V", CC(Q, until_voltage_V=2.5)),
    ("  Rest   for 30\nseconds ", Rest(30.0)),
    # a battctl extension (PyBaMM does not parse SOC limits)
    ("Charge at 1C until 80% SOC", CC(-Q, until_soc=0.8)),
]


@pytest.mark.parametrize("text, step", FORMS)
def test_each_form_reads_to_the_step_by_hand(text, step):
    got = parse_step(text, CELL)
    assert type(got) is type(step)
    for name in step.__dataclass_fields__:
        a, b = getattr(got, name), getattr(step, name)
        assert (a is None and b is None) or a == pytest.approx(b, rel=1e-12), (name, a, b)


def test_cycles_flatten_in_order_and_steps_pass_through():
    cyc = [("Discharge at 1C until 2.5 V", "Rest for 1 hour")] * 2 + [CC(1.0, duration_s=5.0)]
    steps = parse_experiment(cyc, CELL)
    assert [type(s) for s in steps] == [CC, Rest, CC, Rest, CC]
    assert steps[0] == steps[2] == CC(Q, until_voltage_V=2.5) and steps[-1] == CC(1.0, duration_s=5.0)
    assert parse_experiment("Rest for 1 s", CELL) == [Rest(1.0)]


def test_the_dfn_model_defines_1c_too():
    assert parse_experiment(["Discharge at 1C for 1 s"], DFN(CELL)) == [CC(Q, duration_s=1.0)]


def test_a_parsed_1c_discharge_is_the_hand_built_step():
    """The same run, to the bit; and a 1C discharge lasts about an hour (the cell delivers near 2.3 Ah)."""
    model = DFN(options=DFNOptions(mesh=Mesh(6, 4, 6, 6, 6)))
    a = simulate(model, parse_experiment("Discharge at 1C until 2.0 V", CELL), n_out=40)
    b = simulate(model, CC(2.3, until_voltage_V=2.0), n_out=40)
    assert np.array_equal(a.voltage_V, b.voltage_V) and np.array_equal(a.time_s, b.time_s)
    assert a.termination == ["voltage_min"]
    assert a.time_s[-1] == pytest.approx(a.discharged_Ah / Q * 3600.0, rel=1e-6)
    assert 0.9 * Q < a.discharged_Ah <= Q * 1.01


BAD = [
    ("Run US06", "drive-cycle"),
    ("Discharge at 1C until 2.5 V at 25oC", "temperature"),
    ("Rest for 1 hour (1 minute period)", "output_period_s"),
    ("Discharge at 1C until C/50", "cannot end on a current"),
    ("Hold at 4.2 V until 3 V", "voltage hold ends on a current"),
    ("Hold at 1 A for 1 s", "'Hold at' takes a voltage"),
    ("Discharge at 1 Ohm for 1 s", "Ohm"),
    ("Rest until 3 V", "Rest until"),
    ("Discharge at 1C", "'for <duration>' or 'until <condition>'"),
    ("Jump at 1C for 1 s", "instruction"),
    ("Discharge at 1C for 5 fortnights", "duration"),
    ("Discharge at 1C for -5 minutes", "positive"),
    ("Discharge at 1 parsec for 1 s", "unit"),
    ("Discharge at C/0 for 1 s", "C/0"),
    ("Discharge at 1C until 2.5 V until 2.4 V", "once"),
    ("Discharge at 1C until 2.5 V for 1 hour", "before 'until'"),
    ("Discharge at 1C until > 2.5 V", "lower bound"),
    ("Charge at 1C until < 4.2 V", "upper bound"),
    ("", "empty"),
]


@pytest.mark.parametrize("text, why", BAD)
def test_bad_strings_raise_quoting_the_string(text, why):
    with pytest.raises(ValueError) as info:
        parse_experiment([text], CELL)
    msg = str(info.value)
    assert repr(text) in msg and why in msg, msg


def test_bad_arguments():
    with pytest.raises(TypeError, match="cell"):
        parse_experiment("Rest for 1 s", cell=2.3)
    with pytest.raises(TypeError, match="strings"):
        parse_experiment(3, CELL)
    with pytest.raises(TypeError, match="strings"):
        parse_experiment([3], CELL)
    with pytest.raises(ValueError, match="no steps"):
        parse_experiment([], CELL)


def test_cc_from_c_rate():
    assert CC.from_c_rate(1.0, CELL, until_voltage_V=2.0) == CC(Q, until_voltage_V=2.0)
    assert CC.from_c_rate(0.5, DFN(CELL), charge=True, until_soc=0.9) == CC(-0.5 * Q, until_soc=0.9)
    assert CC.from_c_rate(2, CELL, duration_s=60.0).current_A == pytest.approx(2 * Q)
    with pytest.raises(ValueError, match="c_rate"):
        CC.from_c_rate(-1.0, CELL)
    with pytest.raises(TypeError, match="charge"):
        CC.from_c_rate(1.0, CELL, charge="yes")
    with pytest.raises(TypeError, match="cell"):
        CC.from_c_rate(1.0, None)


# ---- agreement with PyBaMM's own parser -------------------------------------------------------
def _pybamm_reading(pybamm, st) -> dict:
    """PyBaMM's step as battctl's quantities: kind, signed value (C-rates in A), terminations."""
    kinds = {"Current": "current", "CRate": "current", "Power": "power", "Voltage": "voltage", "Rest": "rest"}
    kind = kinds[type(st).__name__]
    value = float(st.value) * (Q if type(st).__name__ == "CRate" else 1.0)
    terms = {}
    for t in st.termination:
        name = type(t).__name__
        if name == "VoltageTermination":
            terms["voltage"] = float(t.value)
        elif name == "CRateTermination":
            terms["current"] = float(t.value) * Q
        elif name == "CurrentTermination":
            terms["current"] = float(t.value)
    return {"kind": kind, "value": value, "terms": terms}


def _battctl_reading(step) -> dict:
    if isinstance(step, Rest):
        return {"kind": "rest", "value": 0.0, "terms": {}}
    if isinstance(step, CV):
        return {"kind": "voltage", "value": step.voltage_V,
                "terms": {} if step.until_current_A is None else {"current": step.until_current_A}}
    kind, value = ("current", step.current_A) if isinstance(step, CC) else ("power", step.power_W)
    return {"kind": kind, "value": value,
            "terms": {} if step.until_voltage_V is None else {"voltage": step.until_voltage_V}}


@pytest.mark.parametrize("text, step", [f for f in FORMS if "SOC" not in f[0]])
def test_agrees_with_pybamms_reading(text, step):
    pybamm = pytest.importorskip("pybamm")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = pybamm.step.string(text)
    ours = parse_step(text, CELL)
    a, b = _battctl_reading(ours), _pybamm_reading(pybamm, theirs)
    assert a["kind"] == b["kind"] and a["value"] == pytest.approx(b["value"], rel=1e-12)
    assert a["terms"].keys() == b["terms"].keys()
    for k in a["terms"]:
        assert a["terms"][k] == pytest.approx(b["terms"][k], rel=1e-12)
    if getattr(ours, "duration_s", None) is not None:   # PyBaMM fills in default durations; battctl runs to a limit
        assert ours.duration_s == pytest.approx(float(theirs.duration), rel=1e-12)


def test_agrees_with_pybamm_experiment_cycles():
    pybamm = pytest.importorskip("pybamm")
    cyc = [("Discharge at C/2 until 2.5 V", "Rest for 10 minutes", "Charge at 1 A until 3.6 V",
            "Hold at 3.6 V until C/50")] * 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        theirs = pybamm.Experiment(cyc).steps
    ours = parse_experiment(cyc, CELL)
    assert len(ours) == len(theirs) == 8
    for o, t in zip(ours, theirs):
        a, b = _battctl_reading(o), _pybamm_reading(pybamm, t)
        assert a["kind"] == b["kind"] and a["value"] == pytest.approx(b["value"])
        assert a["terms"] == pytest.approx(b["terms"])
