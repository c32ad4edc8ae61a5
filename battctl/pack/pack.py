"""The battery pack model of thesis eqs. 2.19-2.21, vectorised (C twin: ``csrc/vehicle/pack.{c,h}``).

A pack of ``n_s`` identical cells in series and ``n_p`` parallel strings, each cell an ECM
(open-circuit voltage in series with a resistance, both functions of SOC):

    V_oc = n_s * ocv(SOC),      R_batt = (n_s / n_p) * r(SOC, sign of P)
    dSOC/dt = -(V_oc - sqrt(V_oc^2 - 4 P R_batt)) / (2 Q_batt R_batt)       (2.19)
    I_pack = -Q_batt dSOC/dt,   I = I_pack / n_p                            (2.20)
    V_cell = (V_oc - I_pack R_batt) / n_s                                   (2.21)

with P the power drawn at the pack terminals [W] (positive = discharge), Q_batt = n_p Q_cell
[A s] and I the cell current [A] (positive = discharge).  Eq. 2.20 of the thesis is written with
the opposite sign convention for I; here positive current discharges, as everywhere in battctl.
When P exceeds the largest power the pack can deliver, V_oc^2 / (4 R_batt), eq. 2.19 has no
real solution: the result is flagged (``power_ok`` False) and the current is held at the
maximum-power current V_oc / (2 R_batt), so that nothing non-finite leaves the model.

``n_p`` may be fractional: Table 3.1 of the thesis scales the cell count continuously with
the energy (263 cells for 2 kWh), which :func:`pack_for_energy` reproduces with n_s = 110.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import as_array, as_float
from .ecm import CellECM, dfn_a123_ecm

#: Thesis Table 3.1: pack energy [kWh] -> (number of cells, PHEV curb mass [kg]).
TABLE_3_1: dict[int, tuple[int, float]] = {
    2: (263, 1374.0), 4: (526, 1393.0), 6: (789, 1411.0), 8: (1052, 1430.0),
    10: (1315, 1448.0), 12: (1578, 1467.0), 14: (1841, 1485.0), 16: (2104, 1503.0),
}


@dataclass(frozen=True, eq=False)  # holds arrays: identity semantics
class PackResponse:
    """Pack response to a terminal power at a given SOC (all arrays of the broadcast shape).

    Attributes
    ----------
    soc_rate_per_s : ndarray
        dSOC/dt [1/s].
    current_A : ndarray
        Cell current [A] (positive = discharge).
    voltage_V : ndarray
        Cell terminal voltage [V].
    ocv_V : ndarray
        Cell open-circuit voltage [V].
    power_ok : ndarray of bool
        False where the demanded power exceeds the pack's maximum deliverable power.
    voltage_ok, current_ok : ndarray of bool
        Cell voltage and current inside the ECM's limits (constraints 3.18, 3.19).
    """

    soc_rate_per_s: np.ndarray
    current_A: np.ndarray
    voltage_V: np.ndarray
    ocv_V: np.ndarray
    power_ok: np.ndarray
    voltage_ok: np.ndarray
    current_ok: np.ndarray

    @property
    def feasible(self) -> np.ndarray:
        """All three battery constraints hold."""
        return self.power_ok & self.voltage_ok & self.current_ok


@dataclass(frozen=True, eq=False)  # holds arrays: identity semantics
class Pack:
    """A pack of identical ECM cells, ``n_s`` in series by ``n_p`` strings in parallel.

    Parameters
    ----------
    n_series : float
        Cells in series per string (thesis: 110).
    n_parallel : float
        Parallel strings (thesis: 6; may be fractional, see module docstring).
    ecm : CellECM
        Cell tables (default: :func:`dfn_a123_ecm`, identified from the DFN); resampled to a
        uniform SOC grid (the C twin indexes it directly).
    """

    n_series: float = 110.0
    n_parallel: float = 6.0
    ecm: CellECM = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        object.__setattr__(self, "n_series", as_float(self.n_series, "n_series", lo=0.0, lo_open=True))
        object.__setattr__(self, "n_parallel", as_float(self.n_parallel, "n_parallel", lo=0.0, lo_open=True))
        ecm = dfn_a123_ecm() if self.ecm is None else self.ecm
        if not isinstance(ecm, CellECM):
            raise TypeError(f"ecm: expected a CellECM, got {type(ecm).__name__}")
        d = np.diff(ecm.soc)
        if not np.allclose(d, d[0], rtol=1e-9, atol=0):
            ecm = ecm.uniform(max(101, ecm.soc.size))
        object.__setattr__(self, "ecm", ecm)

    # -- derived quantities -------------------------------------------------------------
    @property
    def n_cells(self) -> float:
        """Number of cells, n_s n_p."""
        return self.n_series * self.n_parallel

    @property
    def capacity_As(self) -> float:
        """Pack charge capacity Q_batt = n_p Q_cell [A s]."""
        return self.n_parallel * self.ecm.capacity_Ah * 3600.0

    def energy_Wh(self) -> float:
        """Open-circuit energy between SOC 0 and 1: n_s n_p Q_cell * integral of ocv dSOC [W h]."""
        e = self.ecm
        ocv = np.interp(np.linspace(0.0, 1.0, 2001), e.soc, e.ocv_V)
        mean = float(np.mean(0.5 * (ocv[1:] + ocv[:-1])))
        return self.n_cells * e.capacity_Ah * mean

    def cell_tables(self, soc) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell ocv [V], discharge and charge resistance [ohm] at ``soc`` (clamped to the table)."""
        e = self.ecm
        s = np.clip(soc, e.soc[0], e.soc[-1])
        return (np.interp(s, e.soc, e.ocv_V), np.interp(s, e.soc, e.r_discharge_ohm),
                np.interp(s, e.soc, e.r_charge_ohm))

    def evaluate(self, power_W, soc) -> PackResponse:
        """Eqs. 2.19-2.21 for terminal power ``power_W`` [W] (positive = discharge) at ``soc``.

        Parameters
        ----------
        power_W, soc : array_like
            Broadcastable arrays; NaN is rejected.

        Returns
        -------
        PackResponse
        """
        p = as_array(power_W, "power_W")
        s = as_array(soc, "soc", lo=0.0, hi=1.0)
        p, s = np.broadcast_arrays(p, s)
        ocv, r_d, r_c = self.cell_tables(s)
        voc = self.n_series * ocv
        rb = (self.n_series / self.n_parallel) * np.where(p >= 0.0, r_d, r_c)
        disc = voc * voc - 4.0 * p * rb
        power_ok = disc >= 0.0
        # I_pack = (Voc - sqrt(disc)) / (2 R) (eq. 2.19 x Q_batt); beyond the maximum power the root
        # is dropped, which holds the current at Voc / (2 R).  Same arithmetic as csrc/vehicle/pack.h.
        ipack = (voc - np.sqrt(np.maximum(disc, 0.0))) * (0.5 / rb)
        icell = ipack * (1.0 / self.n_parallel)
        vcell = (voc - ipack * rb) * (1.0 / self.n_series)
        e = self.ecm
        tol = 1e-12
        voltage_ok = (vcell >= e.v_min_V - tol) & (vcell <= e.v_max_V + tol)
        current_ok = (icell <= e.i_max_discharge_A + tol) & (icell >= -e.i_max_charge_A - tol)
        return PackResponse(-icell * (1.0 / (self.ecm.capacity_Ah * 3600.0)), icell, vcell, ocv, power_ok, voltage_ok,
                          current_ok)

    def power_limits_W(self, soc) -> tuple[np.ndarray, np.ndarray]:
        """Largest discharge and charge terminal powers [W] that keep voltage and current limits.

        Returns ``(p_max, p_min)`` with ``p_min <= 0 <= p_max`` at each ``soc``.
        """
        s = as_array(soc, "soc", lo=0.0, hi=1.0)
        ocv, r_d, r_c = self.cell_tables(s)
        e = self.ecm
        # discharge: cell current limited by i_max and by V >= v_min and by the max-power point
        i_d = np.minimum(np.minimum(e.i_max_discharge_A, (ocv - e.v_min_V) / r_d), ocv / (2 * r_d))
        i_d = np.maximum(i_d, 0.0)
        i_c = np.maximum(np.minimum(e.i_max_charge_A, (e.v_max_V - ocv) / r_c), 0.0)
        p_max = self.n_cells * i_d * (ocv - i_d * r_d)
        p_min = -self.n_cells * i_c * (ocv + i_c * r_c)
        shape = np.shape(soc)
        return p_max.reshape(shape), p_min.reshape(shape)


def pack_for_energy(energy_kWh: float, ecm: CellECM | None = None, n_series: float = 110.0) -> Pack:
    """The pack of thesis Table 3.1 for ``energy_kWh`` (2, 4, ..., 16), or 5 kWh = 110S6P.

    The cell count is Table 3.1's (660 for 5 kWh, Table 2.3); ``n_p = cells / n_series``.
    """
    e = as_float(energy_kWh, "energy_kWh", lo=0.0, lo_open=True)
    n_series = as_float(n_series, "n_series", lo=1.0)
    if e == 5.0:
        cells = 660
    elif e in TABLE_3_1:
        cells = TABLE_3_1[int(e)][0]
    else:
        raise ValueError(f"energy_kWh: {e} is not a Table 3.1 size (2, 4, ..., 16) nor 5")
    return Pack(n_series=n_series, n_parallel=cells / n_series, ecm=ecm)
