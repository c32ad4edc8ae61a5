"""Parameter sets of the DFN: packing order against the C struct, documented windows, validation."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from battctl import _core
from battctl.cell import ocp_neg, ocv
from battctl.params import (A123_MOURA2011, NO_SEI, PACK_ORDER, SEI_BASHASH2011, SEI_RAMADASS2004,
                            CellParameters, pack)
from battctl.params._types import _OPTIONAL, CURVE_SLOTS


def test_curve_slots_match_c():
    assert tuple(name for name, _, _ in CURVE_SLOTS) == _core.DFN_CURVES


def test_pack_order_matches_c_struct():
    assert tuple(name for name, _, _ in PACK_ORDER) == _core.DFN_PARAMS
    packed = pack(A123_MOURA2011, SEI_RAMADASS2004)
    names = _core.DFN_PARAMS
    assert packed[names.index("L_n")] == A123_MOURA2011.length_neg_m
    assert packed[names.index("i0s")] == SEI_RAMADASS2004.exchange_current_A_m2
    assert packed[names.index("R_SEI")] == SEI_RAMADASS2004.resistance_sei_ohm_m2
    # every dataclass field that is a number is packed exactly once
    used = {(o, a) for _, o, a in PACK_ORDER}
    for obj, tag in ((A123_MOURA2011, "cell"), (SEI_RAMADASS2004, "sei")):
        for f in dataclasses.fields(obj):
            if f.name in ("source", "v_min_V", "v_max_V", "capacity_nominal_Ah"):
                continue
            if f.name in _OPTIONAL:   # curves go in the tail, temperatures into the Arrhenius factors
                continue
            assert (tag, f.name) in used, f.name


def test_table_2_1_derived_quantities():
    c = A123_MOURA2011
    # a_j = 3 eps_1 / R_j within the 5 significant digits of Table 2.1
    assert 3 * c.solid_fraction_neg / c.radius_neg_m == pytest.approx(c.surface_area_neg_1_m, rel=1e-3)
    assert 3 * c.solid_fraction_pos / c.radius_pos_m == pytest.approx(c.surface_area_pos_1_m, rel=1e-3)
    assert c.capacity_neg_Ah == pytest.approx(2.70, abs=0.01)


def test_stoichiometry_windows_reach_the_cutoffs_and_hold_nominal_capacity():
    c = A123_MOURA2011
    assert float(ocv(0.0, c)) == pytest.approx(c.v_min_V, abs=1e-4)
    assert float(ocv(1.0, c)) == pytest.approx(c.v_max_V, abs=1e-4)
    assert c.capacity_window_Ah == pytest.approx(2.3, rel=1e-6)
    # equal lithium per SOC step in both electrodes (one cyclable inventory)
    q_p = c.solid_fraction_pos * c.length_pos_m * c.area_m2 * c.conc_max_pos_mol_m3
    q_n = c.solid_fraction_neg * c.length_neg_m * c.area_m2 * c.conc_max_neg_mol_m3
    assert q_n * (c.theta_neg_100pct - c.theta_neg_0pct) == pytest.approx(
        q_p * (c.theta_pos_0pct - c.theta_pos_100pct), rel=1e-5)


def test_graphite_ocp_decreasing_on_window():
    # Proposition 1's only requirement
    x = np.linspace(A123_MOURA2011.theta_neg_0pct, A123_MOURA2011.theta_neg_100pct, 2000)
    assert np.all(np.diff(ocp_neg(x)) < 0)


def test_table_d1_conventions():
    assert SEI_RAMADASS2004.equilibrium_potential_V == 0.4 and SEI_BASHASH2011.equilibrium_potential_V == 0.4
    assert SEI_RAMADASS2004.exchange_current_A_m2 == 1.5e-6
    assert SEI_BASHASH2011.exchange_current_A_m2 == 4e-8
    assert NO_SEI.exchange_current_A_m2 == 0.0


def test_bad_parameters_name_the_field():
    with pytest.raises(ValueError, match="length_neg_m"):
        A123_MOURA2011.replace(length_neg_m=-1.0)
    with pytest.raises(ValueError, match="porosity_sep"):
        A123_MOURA2011.replace(porosity_sep=1.5)
    with pytest.raises(ValueError, match="diffusivity_e_m2_s"):
        A123_MOURA2011.replace(diffusivity_e_m2_s=float("nan"))
    with pytest.raises(TypeError, match="area_m2"):
        A123_MOURA2011.replace(area_m2="big")
    with pytest.raises(ValueError, match="exchange_current_A_m2"):
        SEI_RAMADASS2004.replace(exchange_current_A_m2=-1.0)
    with pytest.raises(TypeError, match="cell"):
        pack(SEI_RAMADASS2004, SEI_RAMADASS2004)
    assert isinstance(A123_MOURA2011, CellParameters)
