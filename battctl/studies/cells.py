"""A sloped-OCV test cell: the A123 cell of Table 2.1 with the NMC811/graphite OCPs of Chen et al. (2020).

Moura 2011's argument around eq. 3.24 rests on a flat open-circuit voltage (LiFePO4).  To run the
thesis pipeline on a sloped one before a full NMC parameter set is available, :func:`nmc_surrogate_cell`
keeps Table 2.1's geometry, transport and kinetics and changes only the thermodynamics:

* OCPs: the closed forms fitted by Chen et al., J. Electrochem. Soc. 167 (2020) 080534, to the LG M50
  cell's electrodes (NMC811 cathode, graphite-SiOx anode; the same expressions as PyBaMM's
  ``nmc_LGM50_ocp_Chen2020`` and ``graphite_LGM50_ocp_Chen2020``, which the tests evaluate as the
  reference), tabulated as cubic Hermite :class:`~battctl.params.curves.Curve` tables with their exact
  derivatives;
* stoichiometry windows: Chen et al. (2020)'s 0 % / 100 % SOC limits, anode 0.0279 / 0.9014 and cathode
  0.9077 / 0.2661 (the open-circuit voltage there is 2.498 V and 4.193 V with the two OCPs above);
* voltage window 2.5-4.2 V: the LG M50's cut-offs (Chen et al. 2020; PyBaMM's Chen2020 set);
* cathode capacity: the cathode's maximum concentration is scaled so that its stoichiometry window holds
  the anode window's charge (a balanced cell, as Table 2.1's windows are; the electrode-balancing
  condition of Mohtat et al., J. Electrochem. Soc. 166 (2019) A3529);
* nominal capacity: the anode window's charge (2.36 Ah).

It is a test chemistry, not a real cell: the LiFePO4 particle size, diffusivity and rate constant are
kept for the NMC electrode.  What it is for is the OCV's slope.
"""
from __future__ import annotations

import numpy as np

from ..params import A123_MOURA2011, CellParameters
from ..params.curves import Curve

#: Chen et al. (2020)'s stoichiometry limits: (anode at 0 %, anode at 100 %, cathode at 0 %, cathode at 100 %).
CHEN2020_WINDOWS = (0.0279, 0.9014, 0.9077, 0.2661)
SOURCE_CHEN2020 = "Chen et al., J. Electrochem. Soc. 167 (2020) 080534"


def nmc811_ocp_chen2020(y) -> np.ndarray:
    """NMC811 open-circuit potential [V] at stoichiometry ``y`` (Chen et al. 2020's fit)."""
    y = np.asarray(y, dtype=float)
    return (-0.8090 * y + 4.4875 - 0.0428 * np.tanh(18.5138 * (y - 0.5542))
            - 17.7326 * np.tanh(15.7890 * (y - 0.3117)) + 17.5842 * np.tanh(15.9308 * (y - 0.3120)))


def _d_nmc(y) -> np.ndarray:
    y = np.asarray(y, dtype=float)

    def sech2(z):
        return 1.0 / np.cosh(z) ** 2

    return (-0.8090 - 0.0428 * 18.5138 * sech2(18.5138 * (y - 0.5542))
            - 17.7326 * 15.7890 * sech2(15.7890 * (y - 0.3117)) + 17.5842 * 15.9308 * sech2(15.9308 * (y - 0.3120)))


def graphite_ocp_chen2020(x) -> np.ndarray:
    """Graphite-SiOx open-circuit potential [V] at stoichiometry ``x`` (Chen et al. 2020's fit)."""
    x = np.asarray(x, dtype=float)
    return (1.9793 * np.exp(-39.3631 * x) + 0.2482 - 0.0909 * np.tanh(29.8538 * (x - 0.1234))
            - 0.04478 * np.tanh(14.9159 * (x - 0.2769)) - 0.0205 * np.tanh(30.4444 * (x - 0.6103)))


def _d_graphite(x) -> np.ndarray:
    x = np.asarray(x, dtype=float)

    def sech2(z):
        return 1.0 / np.cosh(z) ** 2

    return (-1.9793 * 39.3631 * np.exp(-39.3631 * x) - 0.0909 * 29.8538 * sech2(29.8538 * (x - 0.1234))
            - 0.04478 * 14.9159 * sech2(14.9159 * (x - 0.2769)) - 0.0205 * 30.4444 * sech2(30.4444 * (x - 0.6103)))


def nmc_surrogate_cell(n_points: int = 513) -> CellParameters:
    """Table 2.1's cell with Chen et al. (2020)'s NMC811 / graphite OCPs and windows (module docstring).

    Parameters
    ----------
    n_points : int
        Nodes of each OCP table (2 to 2049; graded to the curvature).

    Returns
    -------
    CellParameters
        v_min_V = 2.5, v_max_V = 4.2, capacity_nominal_Ah = the window's charge.
    """
    x0, x1, y0, y1 = CHEN2020_WINDOWS
    base = A123_MOURA2011
    cn = Curve.from_function(graphite_ocp_chen2020, 0.005, 0.95, n_points, method="hermite", dfdx=_d_graphite,
                             spacing="adaptive", name="ocp_neg", source=f"graphite, {SOURCE_CHEN2020}")
    cp = Curve.from_function(nmc811_ocp_chen2020, 0.2, 0.95, n_points, method="hermite", dfdx=_d_nmc,
                             spacing="adaptive", name="ocp_pos", source=f"NMC811, {SOURCE_CHEN2020}")
    q_window = base.capacity_neg_Ah * (x1 - x0)
    q_pos = base.solid_fraction_pos * base.length_pos_m * base.area_m2 * base.conc_max_pos_mol_m3 * 96485.33212 / 3600.0
    c_max_pos = base.conc_max_pos_mol_m3 * q_window / (q_pos * (y0 - y1))
    return base.replace(ocp_neg=cn, ocp_pos=cp, theta_neg_0pct=x0, theta_neg_100pct=x1, theta_pos_0pct=y0,
                        theta_pos_100pct=y1, conc_max_pos_mol_m3=c_max_pos, v_min_V=2.5, v_max_V=4.2,
                        capacity_nominal_Ah=round(q_window, 3),
                        source=f"NMC surrogate: Table 2.1 cell with the NMC811/graphite OCPs and windows of "
                               f"{SOURCE_CHEN2020} (battctl.studies.cells)")


__all__ = ["nmc_surrogate_cell", "nmc811_ocp_chen2020", "graphite_ocp_chen2020", "CHEN2020_WINDOWS"]
