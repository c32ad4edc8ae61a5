"""The A123 ANR26650M1A LiFePO4/graphite cell of Moura (2011), Table 2.1.

Source: S. J. Moura, *Techniques for Battery Health Conscious Power Management via Electrochemical
Modeling and Optimal Control*, PhD thesis, University of Michigan, 2011, Table 2.1 (identified by
Forman et al., ACC 2011).  Table 2.1 lists "porosity of solid" eps_1 and "porosity of electrolyte"
eps_2 (volume fractions); a_j agrees with 3 eps_1 / R_j.

Choices the thesis leaves open (each with its source):

- Open-circuit potentials: graphite of Ramadass et al., J. Electrochem. Soc. 151 (2004) A196 (the
  curve Table D.1 names), LiFePO4 of Afshar et al., Sci. Rep. 7 (2017) 2066 -- see ``csrc/dfn/model/ocp.c``
  and :mod:`battctl.cell.ocp`.
- Electrolyte conductivity kappa(c, T): Valoen and Reimers, J. Electrochem. Soc. 152 (2005) A882
  (the function of Moura's fastDFN); thermodynamic factor 1.
- Initial electrolyte concentration 1000 mol/m^3 (1 M LiPF6; the value of Dualfoil, fastDFN and
  Ramadass 2004's parameter table).
- Stoichiometry windows: where the open-circuit voltage U_p - U_n reaches the thesis's cut-offs
  (2.0 V at 0 % SOC, 3.6 V at 100 %, thesis Sec. 2.1.2 chirp cycle), with the cyclable lithium chosen
  so that the window holds the nominal 2.3 Ah (the electrode-balancing method of Mohtat et al.,
  J. Electrochem. Soc. 166 (2019) A3529).  Table 2.1's electrodes each hold 2.70 Ah, so the window
  is 0.852 of the anode; ``tests/test_dfn_params.py`` recomputes the four numbers.
- Temperature: Table 2.1 is one cell at 298.2 K (``reference_temperature_K``); the thesis gives no
  activation energies, so another ``temperature_K`` raises ``ValueError`` naming the missing ones
  rather than changing only F/RT (which would make a cold cell look better).  Set them, with their
  source, in a copy (:meth:`CellParameters.replace`) to study temperature.
- R_SEI is not here: it belongs to the SEI set (Table D.1 lists 7.4 mOhm m^2; Table 2.1's
  3.691 mOhm m^2 is kept in :data:`battctl.params.NO_SEI`).
"""
from __future__ import annotations

from ._types import CellParameters

A123_MOURA2011 = CellParameters(
    length_neg_m=2.8853e-5,
    length_sep_m=1.6971e-5,
    length_pos_m=6.5205e-5,
    radius_neg_m=3.5961e-6,
    radius_pos_m=1.6371e-7,
    conc_max_neg_mol_m3=2.9482e4,
    conc_max_pos_mol_m3=1.0355e4,
    diffusivity_neg_m2_s=8.2557e-14,
    diffusivity_pos_m2_s=1.7362e-14,
    diffusivity_e_m2_s=6.9114e-10,
    solid_fraction_neg=0.3810,
    solid_fraction_pos=0.4800,
    porosity_neg=0.6190,
    porosity_sep=0.3041,
    porosity_pos=0.5200,
    conductivity_neg_S_m=100.0,
    conductivity_pos_S_m=100.0,
    area_m2=0.3108,
    surface_area_neg_1_m=3.1785e5,
    surface_area_pos_1_m=8.7965e6,
    transfer_coefficient=0.5,
    bruggeman=1.452,
    rate_constant_neg=8.6963e-7,
    rate_constant_pos=1.1267e-7,
    transference_number=0.2495,
    temperature_K=298.2,
    conc_e_init_mol_m3=1000.0,
    theta_neg_0pct=0.00773700,
    theta_neg_100pct=0.85968902,
    theta_pos_0pct=0.85616273,
    theta_pos_100pct=0.00420943,
    v_min_V=2.0,
    v_max_V=3.6,
    capacity_nominal_Ah=2.3,
    reference_temperature_K=298.2,
    source="Moura 2011 PhD thesis, Table 2.1 (A123 ANR26650M1A); OCPs Ramadass 2004 / Afshar 2017",
)
