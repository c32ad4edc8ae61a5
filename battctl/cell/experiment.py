"""Typed experiment steps run by :func:`battctl.cell.dfn.simulate`.

Each step holds one input (current, voltage, power or a sampled current/power profile) and its
stopping conditions.  Limits end a step with a termination reason; they are not errors.
Currents are positive for discharge, powers positive for discharge.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Union

import numpy as np

from .._validate import as_array, as_float
from ..params import CellParameters

_NAN = float("nan")


def _opt(value, name, lo=None, hi=None) -> float:
    return _NAN if value is None else as_float(value, name, lo=lo, hi=hi)


@dataclass(frozen=True)
class CC:
    """Constant current [A] (positive = discharge) until a voltage, an SOC or a duration.

    The voltage limit is a lower bound for discharge and an upper bound for charge, and so is the
    SOC limit.  Without ``duration_s`` the step runs until a limit (the cell's cut-offs always apply).
    """

    current_A: float
    until_voltage_V: Optional[float] = None
    until_soc: Optional[float] = None
    duration_s: Optional[float] = None

    def __post_init__(self) -> None:
        as_float(self.current_A, "current_A")
        _opt(self.until_voltage_V, "until_voltage_V", lo=0.0)
        _opt(self.until_soc, "until_soc", lo=-0.5, hi=1.5)
        _opt(self.duration_s, "duration_s", lo=0.0)

    @classmethod
    def from_c_rate(cls, c_rate: float, cell, *, charge: bool = False, until_voltage_V: Optional[float] = None,
                    until_soc: Optional[float] = None, duration_s: Optional[float] = None) -> "CC":
        """A constant current of ``c_rate`` times the cell's nominal capacity.

        Parameters
        ----------
        c_rate : float
            Magnitude of the current in C (1C = ``capacity_nominal_Ah`` amperes), >= 0.  The direction
            is ``charge``'s, not the sign's: a negative C-rate raises ``ValueError``.
        cell : CellParameters or DFN
            The cell whose ``capacity_nominal_Ah`` [Ah] defines 1C (a DFN model: its ``cell``).
        charge : bool
            Charge (negative current) instead of discharge (positive current, battctl's convention).
        until_voltage_V, until_soc, duration_s : float, optional
            As for :class:`CC` (the voltage and SOC limits are lower bounds on discharge, upper on charge).

        Returns
        -------
        CC
            ``CC(current_A=+-c_rate * capacity_nominal_Ah, ...)`` [A].
        """
        c = as_float(c_rate, "c_rate", lo=0.0)
        if not isinstance(charge, bool):
            raise TypeError(f"charge: expected a bool, got {type(charge).__name__}")
        cap = nominal_capacity_Ah(cell)
        return cls(-c * cap if charge else c * cap, until_voltage_V=until_voltage_V, until_soc=until_soc,
                   duration_s=duration_s)


def nominal_capacity_Ah(cell) -> float:
    """``capacity_nominal_Ah`` [Ah] of a :class:`~battctl.params.CellParameters` or of a DFN model's cell."""
    inner = getattr(cell, "cell", None)
    if isinstance(inner, CellParameters):
        cell = inner
    if not isinstance(cell, CellParameters):
        raise TypeError(f"cell: expected CellParameters or a DFN model, got {type(cell).__name__}")
    return float(cell.capacity_nominal_Ah)


@dataclass(frozen=True)
class CV:
    """Constant terminal voltage [V] until the current's magnitude falls below ``until_current_A`` or a duration."""

    voltage_V: float
    until_current_A: Optional[float] = None
    duration_s: Optional[float] = None

    def __post_init__(self) -> None:
        as_float(self.voltage_V, "voltage_V", lo=0.0, lo_open=True)
        _opt(self.until_current_A, "until_current_A", lo=0.0)
        _opt(self.duration_s, "duration_s", lo=0.0)
        if self.until_current_A is None and self.duration_s is None:
            raise ValueError("CV: give until_current_A or duration_s")


@dataclass(frozen=True)
class CP:
    """Constant power [W] (positive = discharge, P = V I) until a voltage, SOC or duration."""

    power_W: float
    until_voltage_V: Optional[float] = None
    until_soc: Optional[float] = None
    duration_s: Optional[float] = None

    def __post_init__(self) -> None:
        as_float(self.power_W, "power_W")
        _opt(self.until_voltage_V, "until_voltage_V", lo=0.0)
        _opt(self.until_soc, "until_soc", lo=-0.5, hi=1.5)
        _opt(self.duration_s, "duration_s", lo=0.0)


@dataclass(frozen=True)
class Rest:
    """Zero current for ``duration_s`` seconds."""

    duration_s: float

    def __post_init__(self) -> None:
        as_float(self.duration_s, "duration_s", lo=0.0)


@dataclass(frozen=True, eq=False)
class Profile:
    """A sampled input held constant over each sample (zero-order hold), e.g. a 1-Hz drive cycle.

    Parameters
    ----------
    values : array_like
        Current [A] (``kind="current"``), power [W] (``kind="power"``) or terminal voltage [V]
        (``kind="voltage"``), one per sample.
    dt_s : float
        Sample period [s].
    kind : {"current", "power", "voltage"}
    """

    values: np.ndarray
    dt_s: float = 1.0
    kind: str = "current"

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", as_array(self.values, "values", ndim=1, min_size=1))
        as_float(self.dt_s, "dt_s", lo=0.0, lo_open=True)
        if not isinstance(self.kind, str) or self.kind not in ("current", "power", "voltage"):
            raise ValueError(f"kind: expected 'current', 'power' or 'voltage', got {self.kind!r}")

    @property
    def duration_s(self) -> float:
        return len(self.values) * self.dt_s


Step = Union[CC, CV, CP, Rest, Profile]

__all__ = ["CC", "CV", "CP", "Rest", "Profile", "Step"]
