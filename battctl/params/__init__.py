"""Published parameter sets: the A123 LiFePO4 cell (Moura 2011 Table 2.1) and the SEI sets of Table D.1.

:func:`from_pybamm` reads a PyBaMM parameter set (:mod:`battctl.params.pybamm_import`), :func:`from_bpx`
a BPX file (:mod:`battctl.params.bpx_import`).
``NO_SEI`` switches the side reaction off (i_0,s = 0) and keeps Table 2.1's R_SEI = 3.691 mOhm m^2.
"""
from __future__ import annotations

from ._types import PACK_ORDER, CellParameters, SEIParameters, pack
from .bpx_import import from_bpx
from .moura2011_a123 import A123_MOURA2011
from .pybamm_import import ImportReport, PyBaMMImportError, from_pybamm
from .sei_bashash2011 import SEI_BASHASH2011
from .sei_ramadass2004 import SEI_RAMADASS2004

NO_SEI = SEIParameters(
    exchange_current_A_m2=0.0,
    equilibrium_potential_V=0.4,
    molar_mass_kg_mol=0.073,
    density_kg_m3=2100.0,
    conductivity_S_m=1.0,
    resistance_sei_ohm_m2=3.691e-3,
    source="side reaction off; R_SEI of Moura 2011 Table 2.1",
)

__all__ = ["CellParameters", "SEIParameters", "pack", "PACK_ORDER", "A123_MOURA2011", "SEI_RAMADASS2004",
           "SEI_BASHASH2011", "NO_SEI", "from_pybamm", "ImportReport", "PyBaMMImportError", "from_bpx"]
