"""PyBaMM experiment strings as battctl's typed steps (:mod:`battctl.cell.experiment`).

:func:`parse_experiment` reads the sentences of ``pybamm.Experiment`` -- "Discharge at 1C until
2.5 V", "Charge at 0.5C for 2 hours or until 4.2 V", "Hold at 4.2 V until C/50", "Rest for 1 hour",
"Discharge at 10 W until 3 V" -- with PyBaMM's reading of each (``pybamm.step.string``), which
``tests/test_experiment_strings.py`` checks where PyBaMM is installed:

- Instruction: "Discharge at X" (current positive, battctl's sign), "Charge at X" (negative),
  "Hold at X", "Rest".  A voltage X is a hold whatever the verb (the direction of a voltage is not
  enforced, as in PyBaMM).
- X: a current "2 A", "500 mA"; a C-rate "1C", "0.5 C", "C/2" (times the cell's
  ``capacity_nominal_Ah``); a power "10 W", "500 mW"; a voltage "4.2 V", "4200 mV".
- Duration "for N unit" with unit seconds/s/sec, minutes/min/m, hours/h/hr; termination
  "until Y" (or "or until Y" after a duration).  PyBaMM needs at least one of the two, and so does
  this parser; a step without a duration runs until its termination or the cell's cut-offs.
- Terminations battctl's steps hold: a voltage for current and power steps (a lower bound on
  discharge, an upper bound on charge; an explicit "<" / ">" must agree with that), a current or
  C-rate for a hold (its magnitude: ``CV.until_current_A``), and -- a battctl extension PyBaMM does
  not parse -- "80% SOC" for current and power steps (``until_soc``).
- Sequences: a list of strings, with tuples (or lists) of strings as PyBaMM's cycles, flattened in
  order; ``[("Discharge at 1C until 2.5 V", "Rest for 1 hour")] * 3`` is ordinary Python.  battctl
  steps may be mixed in and pass through.

Refused with a ``ValueError`` that quotes the string and says what is missing: temperatures ("at
25oC": battctl's cell is isothermal at ``CellParameters.temperature_K``), sampling periods ("(1
minute period)": use ``simulate(..., output_period_s=...)``), drive cycles ("Run US06": build a
:class:`~battctl.cell.experiment.Profile`), resistances ("Ohm"), "Rest until ...", current limits on
current or power steps, voltage or SOC limits on holds, and anything else PyBaMM's grammar does not
have.
"""
from __future__ import annotations

import re
from typing import Optional, Sequence, Union

from .experiment import CC, CP, CV, Profile, Rest, Step, nominal_capacity_Ah

_NUM = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
_TIME_UNITS = {"second": 1.0, "seconds": 1.0, "s": 1.0, "sec": 1.0, "secs": 1.0,
               "minute": 60.0, "minutes": 60.0, "m": 60.0, "min": 60.0, "mins": 60.0,
               "hour": 3600.0, "hours": 3600.0, "h": 3600.0, "hr": 3600.0, "hrs": 3600.0}
_ELECTRIC_UNITS = {"A": ("current", 1.0), "mA": ("current", 1e-3), "V": ("voltage", 1.0), "mV": ("voltage", 1e-3),
                   "W": ("power", 1.0), "mW": ("power", 1e-3), "kW": ("power", 1e3)}
_STEP_TYPES = (CC, CV, CP, Rest, Profile)


def _fail(text: str, why: str) -> ValueError:
    return ValueError(f"strings: {text!r}: {why}")


def _duration_s(text: str, s: str) -> float:
    m = re.fullmatch(rf"({_NUM}) ?([A-Za-z]+)", s)
    if m is None or m.group(2) not in _TIME_UNITS:
        raise _fail(text, f"cannot read the duration {s!r}: expected a number and seconds, minutes or hours "
                          f"(e.g. 'for 10 minutes')")
    t = float(m.group(1)) * _TIME_UNITS[m.group(2)]
    if not t > 0.0:
        raise _fail(text, f"the duration must be positive, got {s!r}")
    return t


def _electric(text: str, s: str, capacity_Ah: float) -> tuple[str, float]:
    """(kind, value in SI) of "2 A", "C/2", "0.5C", "10 W", "4.2 V"; C-rates become currents [A]."""
    m = re.fullmatch(rf"C ?/ ?({_NUM})", s)
    if m is not None:
        den = float(m.group(1))
        if den == 0.0:
            raise _fail(text, f"C/0 is not a C-rate ({s!r})")
        return "current", capacity_Ah / den
    m = re.fullmatch(rf"({_NUM}) ?([A-Za-z]+)", s)
    if m is None:
        raise _fail(text, f"cannot read {s!r}: expected a number with A, mA, C, W or V (e.g. '1C', 'C/2', '2 A')")
    v, unit = float(m.group(1)), m.group(2)
    if unit == "C":
        return "current", v * capacity_Ah
    if unit in ("Ohm", "ohm", "Ohms", "mOhm"):
        raise _fail(text, "resistance-controlled steps (Ohm) are not supported; use a power or current step")
    if unit not in _ELECTRIC_UNITS:
        raise _fail(text, f"unknown unit {unit!r} in {s!r}: expected A, mA, C, W, mW, kW, V or mV")
    kind, scale = _ELECTRIC_UNITS[unit]
    return kind, v * scale


def _termination(text: str, s: str, capacity_Ah: float) -> tuple[str, float, Optional[str]]:
    """(kind, value, operator) of a termination: "2.5 V", "< 2.5 V", "C/50", "50 mA", "80% SOC"."""
    op = None
    if s[:1] in "<>" and s:
        op, s = s[0], s[1:].strip()
    m = re.fullmatch(rf"({_NUM}) ?% ?SOC", s, flags=re.IGNORECASE)
    if m is not None:
        return "soc", float(m.group(1)) / 100.0, op
    kind, v = _electric(text, s, capacity_Ah)
    return kind, v, op


def _split(text: str) -> tuple[str, Optional[str], Optional[str]]:
    """(instruction, duration, termination) of a normalised sentence."""
    if text.count(" until ") > 1:
        raise _fail(text, "'until' may appear once")
    head, _, term = text.partition(" until ")
    term = term or None
    if term is not None and " for " in term:
        raise _fail(text, "the duration comes before 'until' (e.g. 'Charge at 1C for 1 hour or until 4.2 V')")
    if term is not None and head.endswith(" or"):
        head = head[:-3]
    if head.count(" for ") > 1:
        raise _fail(text, "'for' may appear once")
    instr, _, dur = head.partition(" for ")
    dur = dur or None
    if term is None and dur is None:
        raise _fail(text, "a step needs 'for <duration>' or 'until <condition>' (e.g. 'Discharge at 1C until 2.5 V')")
    return instr, dur, term


def _parse_step(text: str, cell) -> Step:
    """One PyBaMM experiment sentence as a battctl step (grammar: the module docstring).

    Parameters
    ----------
    text : str
        E.g. "Discharge at 1C until 2.5 V".
    cell : CellParameters or DFN
        Defines 1C (``capacity_nominal_Ah`` [Ah]).

    Returns
    -------
    CC, CV, CP or Rest
    """
    if not isinstance(text, str):
        raise TypeError(f"strings: expected experiment strings, got {type(text).__name__}")
    cap = nominal_capacity_Ah(cell)
    s = " ".join(text.split())
    low = s.lower()
    if not s:
        raise _fail(text, "an empty step")
    if re.search(r"\d ?(oC|°C|degC|K)\b", s) or "oc" in low.split():
        raise _fail(text, "temperatures in steps are not supported: battctl's cell is isothermal at "
                          "CellParameters.temperature_K (set it with cell.replace(temperature_K=...))")
    if "period" in low:
        raise _fail(text, "sampling periods are not supported in steps: pass output_period_s to simulate()")
    if low.startswith("run "):
        raise _fail(text, "drive-cycle steps ('Run ...') are not supported: build a Profile from the cycle's samples")
    instr, dur, term = _split(s)
    duration = _duration_s(text, dur) if dur is not None else None
    if instr.lower() == "rest":
        if term is not None:
            raise _fail(text, "'Rest until ...' is not supported: a battctl Rest has only a duration ('Rest for 1 hour')")
        return Rest(duration)
    m = re.fullmatch(r"(discharge|charge|hold) at (.+)", instr, flags=re.IGNORECASE)
    if m is None:
        raise _fail(text, "the instruction must be 'Discharge at X', 'Charge at X', 'Hold at X' or 'Rest'")
    verb = m.group(1).lower()
    kind, value = _electric(text, m.group(2).strip(), cap)
    sign = -1.0 if verb == "charge" else 1.0
    t_kind, t_val, t_op = _termination(text, term, cap) if term is not None else (None, None, None)
    if kind == "voltage":
        if t_kind not in (None, "current"):
            raise _fail(text, f"a voltage hold ends on a current ('until C/50', 'until 50 mA') or a duration, "
                              f"not on {'an SOC' if t_kind == 'soc' else 'a ' + t_kind}")
        if t_kind is not None and t_op == ">":
            raise _fail(text, "a hold ends when the current's magnitude falls below the limit ('<' or no operator)")
        return CV(value, until_current_A=abs(t_val) if t_kind == "current" else None, duration_s=duration)
    if verb == "hold":
        raise _fail(text, "'Hold at' takes a voltage ('Hold at 4.2 V until C/50'); use Discharge or Charge "
                          "for a current or power")
    signed = sign * value
    if t_kind == "current":
        raise _fail(text, "a current or power step cannot end on a current: give a voltage, an SOC or a duration")
    if t_kind is not None and t_op is not None:
        want = "<" if signed > 0 else ">"
        if t_op != want:
            raise _fail(text, f"the limit of a {'discharge' if signed > 0 else 'charge'} step is a "
                              f"{'lower' if want == '<' else 'upper'} bound ('{want}'), got '{t_op}'")
    v_lim = t_val if t_kind == "voltage" else None
    soc_lim = t_val if t_kind == "soc" else None
    if kind == "current":
        return CC(signed, until_voltage_V=v_lim, until_soc=soc_lim, duration_s=duration)
    return CP(signed, until_voltage_V=v_lim, until_soc=soc_lim, duration_s=duration)


def parse_experiment(strings: Union[str, Sequence], cell) -> list[Step]:
    """PyBaMM experiment strings as a list of battctl steps, for :func:`battctl.cell.dfn.simulate`.

    Parameters
    ----------
    strings : str or sequence
        One sentence, or a list whose items are sentences, tuples / lists of sentences (PyBaMM's
        cycles, flattened in order) or battctl steps (passed through).
    cell : CellParameters or DFN
        The cell whose ``capacity_nominal_Ah`` [Ah] defines 1C.

    Returns
    -------
    list of Step
        One step per sentence, in order (currents [A] and powers [W] positive on discharge).

    Raises
    ------
    ValueError
        Quoting a sentence battctl cannot run, and saying why (see the module docstring).
    """
    nominal_capacity_Ah(cell)   # a bad cell raises before any sentence
    items = [strings] if isinstance(strings, str) else strings
    if not isinstance(items, (list, tuple)):
        raise TypeError(f"strings: expected a string or a list of strings, got {type(strings).__name__}")
    out: list[Step] = []
    for item in items:
        group = item if isinstance(item, (list, tuple)) else (item,)
        for s in group:
            if isinstance(s, _STEP_TYPES):
                out.append(s)
            elif isinstance(s, str):
                out.append(_parse_step(s, cell))
            else:
                raise TypeError(f"strings: expected experiment strings or steps, got {type(s).__name__}")
    if not out:
        raise ValueError("strings: no steps")
    return out


__all__ = ["parse_experiment"]
