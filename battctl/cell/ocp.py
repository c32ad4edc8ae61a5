"""Open-circuit potentials, electrolyte conductivity, OCV(SOC) and the SOC <-> stoichiometry maps.

The built-in curves are the ones of ``csrc/dfn/model/ocp.c`` (sources there): graphite of Ramadass et al. (2004),
LiFePO4 of Afshar et al. (2017), conductivity of Valoen and Reimers (2005).  A cell with tabulated OCPs
(:class:`~battctl.params.curves.Curve` in ``ocp_neg`` / ``ocp_pos``) uses those in :func:`ocv`.
"""
from __future__ import annotations

import numpy as np

from .._validate import as_array
from ..params import CellParameters


def ocp_neg(x) -> np.ndarray:
    """Graphite open-circuit potential [V] at stoichiometry ``x`` (clamped to [1e-6, 1])."""
    x = np.clip(as_array(x, "x").reshape(np.shape(x)), 1e-6, 1.0)
    sx = np.sqrt(x)
    return (0.7222 + 0.1387 * x + 0.029 * sx - 0.0172 / x + 0.0019 / (x * sx) + 0.2808 * np.exp(0.9 - 15.0 * x)
            - 0.7984 * np.exp(0.4465 * x - 0.4108))


def ocp_pos(y) -> np.ndarray:
    """LiFePO4 open-circuit potential [V] at stoichiometry ``y``."""
    y = as_array(y, "y").reshape(np.shape(y))
    return 3.4077 - 0.020269 * y + 0.5 * np.exp(-150.0 * y) - 0.9 * np.exp(-30.0 * (1.0 - y))


def kappa_e(c, T) -> np.ndarray:
    """Electrolyte conductivity [S/m] at concentration ``c`` [mol/m^3] and temperature ``T`` [K]."""
    c = np.asarray(c, dtype=float)
    s = (-10.5 + 0.668e-3 * c + 0.494e-6 * c * c) + (0.074 - 1.78e-5 * c - 8.86e-10 * c * c) * T \
        + (-6.96e-5 + 2.8e-8 * c) * T * T
    return 1e-4 * c * s * s


def stoichiometry(soc, cell: CellParameters) -> tuple[np.ndarray, np.ndarray]:
    """Electrode stoichiometries (theta_n, theta_p) at cell SOC ``soc`` (thesis definition, no lithium lost)."""
    if not isinstance(cell, CellParameters):
        raise TypeError(f"cell: expected CellParameters, got {type(cell).__name__}")
    s = as_array(soc, "soc").reshape(np.shape(soc))
    tn = cell.theta_neg_0pct + s * (cell.theta_neg_100pct - cell.theta_neg_0pct)
    tp = cell.theta_pos_0pct + s * (cell.theta_pos_100pct - cell.theta_pos_0pct)
    return tn, tp


def soc_from_theta_neg(theta_n, cell: CellParameters) -> np.ndarray:
    """Cell SOC from the averaged anode stoichiometry (the thesis's definition)."""
    t = as_array(theta_n, "theta_n").reshape(np.shape(theta_n))
    return (t - cell.theta_neg_0pct) / (cell.theta_neg_100pct - cell.theta_neg_0pct)


def electrode_ocp(cell: CellParameters, electrode: str, x) -> np.ndarray:
    """The cell's open-circuit potential [V] of ``electrode`` ("neg" or "pos") at stoichiometry ``x``:
    its tabulated curve where the cell has one, else the built-in closed form."""
    if electrode not in ("neg", "pos"):
        raise ValueError(f"electrode: 'neg' or 'pos', got {electrode!r}")
    curve = cell.ocp_neg if electrode == "neg" else cell.ocp_pos
    if curve is not None:
        return curve(as_array(x, "x").reshape(np.shape(x)))
    return ocp_neg(x) if electrode == "neg" else ocp_pos(x)


def ocv(soc, cell: CellParameters) -> np.ndarray:
    """Open-circuit voltage U_p(theta_p(SOC)) - U_n(theta_n(SOC)) [V] (the cell's curves)."""
    tn, tp = stoichiometry(soc, cell)
    return electrode_ocp(cell, "pos", tp) - electrode_ocp(cell, "neg", tn)
