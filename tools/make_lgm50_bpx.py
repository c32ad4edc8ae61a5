"""Write tests/data/lgm50_chen2020_bpx.json: the LG M50 (INR21700 M50) cell of Chen et al. as a BPX file.

Source of every number: C.-H. Chen, F. Brosa Planella, K. O'Regan, D. Gastol, W. D. Widanage and
E. Kendrick, "Development of Experimental Techniques for Parameterization of Multi-scale Lithium-ion
Battery Models", J. Electrochem. Soc. 167 (2020) 080534 -- the values PyBaMM's "Chen2020" parameter
set holds (tests/test_bpx_import.py compares the file with that set where PyBaMM is installed).
The electrolyte's diffusivity and conductivity are the fits of Nyman, Behm and Lindbergh,
Electrochim. Acta 53 (2008) 6356, that Chen et al. use.  The rate constants' activation energies
(35 kJ/mol graphite, 17.8 kJ/mol NMC) are PyBaMM's Chen2020 set's; the paper, measured at 25 C, gives
none, and none is given here for the transport properties (a BPX reader must then refuse another
temperature rather than guess).

Conversions into BPX's conventions (see battctl/params/bpx_import.py for the reverse):

- BPX's "Reaction rate constant [mol.m-2.s-1]" k_BPX = k c_max sqrt(c_e0) / F from Chen's
  k [A m^-2 (m^3/mol)^1.5] in i0 = k sqrt(c_e c_s (c_max - c_s)), c_e0 = 1000 mol/m^3.
- "Surface area per unit volume [m-1]" a = 3 eps_s / R; "Transport efficiency" eps^1.5 (Bruggeman 1.5);
  electrode conductivities are Chen's values with no Bruggeman correction (PyBaMM's set applies
  exponent 0 in the solid), i.e. already effective, as BPX defines them.
- OCPs as tables: Chen's fitted OCP functions (the paper's eqs. for graphite and NMC 811) sampled at
  201 equal steps of stoichiometry on [0, 1].

Run from the repository root: ``python tools/make_lgm50_bpx.py`` (needs numpy; ``bpx`` to validate).
"""
from __future__ import annotations

import json
import math
import pathlib
import sys

import numpy as np

F = 96485.33212
CE0 = 1000.0
OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data" / "lgm50_chen2020_bpx.json"


def u_graphite(x):
    """Chen 2020 graphite (LG M50 anode) OCP fit [V] over stoichiometry."""
    return (1.9793 * np.exp(-39.3631 * x) + 0.2482 - 0.0909 * np.tanh(29.8538 * (x - 0.1234))
            - 0.04478 * np.tanh(14.9159 * (x - 0.2769)) - 0.0205 * np.tanh(30.4444 * (x - 0.6103)))


def u_nmc(y):
    """Chen 2020 NMC 811 (LG M50 cathode) OCP fit [V] over stoichiometry."""
    return (-0.8090 * y + 4.4875 - 0.0428 * np.tanh(18.5138 * (y - 0.5542))
            - 17.7326 * np.tanh(15.7890 * (y - 0.3117)) + 17.5842 * np.tanh(15.9308 * (y - 0.3120)))


def build() -> dict:
    x = np.linspace(0.0, 1.0, 201)
    neg = dict(eps=0.25, eps_s=0.75, L=85.2e-6, R=5.86e-6, cmax=33133.0, D=3.3e-14, sigma=215.0, k=6.48e-7,
               Ea=35000.0, sto=(0.0279, 0.9014), ocp=u_graphite(x))
    pos = dict(eps=0.335, eps_s=0.665, L=75.6e-6, R=5.22e-6, cmax=63104.0, D=4.0e-15, sigma=0.18, k=3.42e-6,
               Ea=17800.0, sto=(0.2661, 0.9084), ocp=u_nmc(x))

    def electrode(e):
        return {
            "Thickness [m]": e["L"],
            "Porosity": e["eps"],
            "Transport efficiency": e["eps"] ** 1.5,
            "Conductivity [S.m-1]": e["sigma"],
            "Minimum stoichiometry": e["sto"][0],
            "Maximum stoichiometry": e["sto"][1],
            "Maximum concentration [mol.m-3]": e["cmax"],
            "Particle radius [m]": e["R"],
            "Surface area per unit volume [m-1]": 3.0 * e["eps_s"] / e["R"],
            "Diffusivity [m2.s-1]": e["D"],
            "OCP [V]": {"x": [round(float(v), 6) for v in x], "y": [round(float(v), 7) for v in e["ocp"]]},
            "Entropic change coefficient [V.K-1]": 0.0,
            "Reaction rate constant [mol.m-2.s-1]": e["k"] * e["cmax"] * math.sqrt(CE0) / F,
            "Reaction rate constant activation energy [J.mol-1]": e["Ea"],
        }

    return {
        "Header": {
            "BPX": "1.0.0",
            "Title": "LG M50 (INR21700 M50), Chen et al. 2020",
            "Description": "Cylindrical 21700 NMC811 / graphite-SiOx cell, 5 Ah; a single-material graphite anode "
                           "as in the paper's DFN",
            "References": "C.-H. Chen et al., J. Electrochem. Soc. 167 (2020) 080534; electrolyte: A. Nyman et al., "
                          "Electrochim. Acta 53 (2008) 6356",
            "Model": "DFN",
        },
        "Parameterisation": {
            "Cell": {
                "Electrode area [m2]": 0.065 * 1.58,
                "Number of electrode pairs connected in parallel to make a cell": 1,
                "Lower voltage cut-off [V]": 2.5,
                "Upper voltage cut-off [V]": 4.2,
                "Nominal cell capacity [A.h]": 5.0,
                "Reference temperature [K]": 298.15,
                "Volume [m3]": 2.42e-5,
                "External surface area [m2]": 5.31e-3,
            },
            "Electrolyte": {
                "Cation transference number": 0.2594,
                "Diffusivity [m2.s-1]": "8.794e-11 * (x / 1000) ** 2 - 3.972e-10 * (x / 1000) + 4.862e-10",
                "Conductivity [S.m-1]": "0.1297 * (x / 1000) ** 3 - 2.51 * (x / 1000) ** 1.5 + 3.329 * (x / 1000)",
            },
            "Negative electrode": electrode(neg),
            "Positive electrode": electrode(pos),
            "Separator": {"Thickness [m]": 12e-6, "Porosity": 0.47, "Transport efficiency": 0.47 ** 1.5},
        },
        "State": {
            "Initial conditions": {"Initial state-of-charge": 1.0, "Initial temperature [K]": 298.15,
                                   "Initial electrolyte concentration [mol.m-3]": CE0},
            "Thermal environment": {"Ambient temperature [K]": 298.15},
        },
    }


def main() -> int:
    obj = build()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(obj, indent=1) + "\n", encoding="utf-8")
    try:
        import bpx
    except ImportError:
        print(f"wrote {OUT} (bpx not installed: not validated)")
        return 0
    bpx.parse_bpx_file(OUT)
    print(f"wrote {OUT}; bpx {bpx.__version__} validates it")
    return 0


if __name__ == "__main__":
    sys.exit(main())
