"""Parameter dataclasses of the DFN cell and of its SEI side reaction (SI units in the names)."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from typing import Optional

import numpy as np

from .curves import Curve, check_covers

R_GAS = 8.314462618
#: The curve slots of a cell, in the C core's order (``_core.DFN_CURVES``): (field, what x is, unit of y).
CURVE_SLOTS: tuple[tuple[str, str, str], ...] = (
    ("ocp_neg", "stoichiometry", "V"), ("ocp_pos", "stoichiometry", "V"),
    ("conductivity_e", "c_e [mol/m^3]", "S/m"), ("diffusivity_e", "c_e [mol/m^3]", "m^2/s"),
    ("diffusivity_neg", "stoichiometry", "m^2/s"), ("diffusivity_pos", "stoichiometry", "m^2/s"),
)
#: Arrhenius factors: (activation-energy field, the rate or transport property it scales).
ARRHENIUS: tuple[tuple[str, str], ...] = (
    ("activation_energy_rate_neg_J_mol", "rate_constant_neg"),
    ("activation_energy_rate_pos_J_mol", "rate_constant_pos"),
    ("activation_energy_diffusivity_neg_J_mol", "diffusivity_neg_m2_s"),
    ("activation_energy_diffusivity_pos_J_mol", "diffusivity_pos_m2_s"),
    ("activation_energy_diffusivity_e_J_mol", "diffusivity_e_m2_s"),
    ("activation_energy_conductivity_e_J_mol", "conductivity_e"),
)
_OPTIONAL = {name for name, _, _ in CURVE_SLOTS} | {e for e, _ in ARRHENIUS} | {"reference_temperature_K"}


class _ShortRepr:
    """A one-line repr for parameter sets (signatures and ``help()`` show defaults by their repr):
    the class, the start of ``source`` and a digest of the values, so that a changed copy prints
    differently.  Equality, hashing and pickling stay the dataclass's; :meth:`to_pandas` and
    :meth:`describe` give the whole table."""

    def digest(self) -> str:
        """8 hex digits of SHA-1 over the field values (stable across runs and machines)."""
        import hashlib

        text = ";".join(f"{f.name}={getattr(self, f.name)!r}" for f in fields(self))
        return hashlib.sha1(text.encode()).hexdigest()[:8]

    def __repr__(self) -> str:
        src = self.source if len(self.source) <= 40 else self.source[:40].rsplit(" ", 1)[0].rstrip(" ,;(") + " ..."
        return f"{type(self).__name__}({src!r}, digest {self.digest()})"

    def to_pandas(self):
        """Every field as a :class:`pandas.Series` indexed by field name (the name carries the unit)."""
        import pandas as pd

        return pd.Series({f.name: getattr(self, f.name) for f in fields(self)}, name=type(self).__name__, dtype=object)

    def describe(self) -> str:
        """The full table as text, one field a line."""
        return "\n".join(f"{f.name:28s} {getattr(self, f.name)!r}" for f in fields(self))


def _check_positive(obj, skip=()) -> None:
    for f in fields(obj):
        v = getattr(obj, f.name)
        if f.name == "source" or f.name in skip or f.name in _OPTIONAL:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise TypeError(f"{f.name}: expected a real number, got {type(v).__name__}")
        if not math.isfinite(v):
            raise ValueError(f"{f.name}: expected a finite number, got {v}")


@dataclass(frozen=True, repr=False)   # the short repr of _ShortRepr
class CellParameters(_ShortRepr):
    """Doyle-Fuller-Newman parameters of one cell (Moura 2011, Table 2.1 naming).

    Every field is SI; the unit is in the name.  Sweeps use :func:`dataclasses.replace`.
    ``theta_*`` are the electrode stoichiometries at 0 % and 100 % SOC.

    Material curves: each slot of :data:`CURVE_SLOTS` is either ``None`` -- the built-in closed form
    of the A123 cell (graphite of Ramadass 2004, LiFePO4 of Afshar 2017, Valoen-Reimers
    conductivity kappa(c, T)) or the constant scalar field (diffusivities) -- or a
    :class:`~battctl.params.curves.Curve` that the C core interpolates, with analytic derivatives:
    ``ocp_neg`` / ``ocp_pos`` over stoichiometry [V], ``conductivity_e`` and ``diffusivity_e`` over the
    electrolyte concentration [mol/m^3] (S/m, m^2/s), ``diffusivity_neg`` / ``diffusivity_pos`` over
    stoichiometry [m^2/s].  Where a diffusivity curve is given, the scalar field is its value at the
    initial state, used only where one number is needed (scales, the surface-concentration field).

    Temperature: the model is isothermal at ``temperature_K``.  Rate constants and transport
    properties are given at ``reference_temperature_K`` and scaled by the Arrhenius factor
    exp(E_a / R (1/T_ref - 1/T)) of their ``activation_energy_*_J_mol`` (:data:`ARRHENIUS`).
    ``reference_temperature_K=None`` means "given at ``temperature_K``" (no scaling).  A temperature
    other than the reference with an activation energy unknown (``None``) raises ``ValueError``
    naming it: the built-in Valoen-Reimers conductivity carries its own temperature dependence and
    needs none.  The OCPs carry no entropic term.
    """

    length_neg_m: float
    length_sep_m: float
    length_pos_m: float
    radius_neg_m: float
    radius_pos_m: float
    conc_max_neg_mol_m3: float
    conc_max_pos_mol_m3: float
    diffusivity_neg_m2_s: float
    diffusivity_pos_m2_s: float
    diffusivity_e_m2_s: float
    solid_fraction_neg: float
    solid_fraction_pos: float
    porosity_neg: float
    porosity_sep: float
    porosity_pos: float
    conductivity_neg_S_m: float
    conductivity_pos_S_m: float
    area_m2: float
    surface_area_neg_1_m: float
    surface_area_pos_1_m: float
    transfer_coefficient: float
    bruggeman: float
    rate_constant_neg: float
    rate_constant_pos: float
    transference_number: float
    temperature_K: float
    conc_e_init_mol_m3: float
    theta_neg_0pct: float
    theta_neg_100pct: float
    theta_pos_0pct: float
    theta_pos_100pct: float
    v_min_V: float
    v_max_V: float
    capacity_nominal_Ah: float
    source: str = ""
    ocp_neg: Optional[Curve] = None
    ocp_pos: Optional[Curve] = None
    conductivity_e: Optional[Curve] = None
    diffusivity_e: Optional[Curve] = None
    diffusivity_neg: Optional[Curve] = None
    diffusivity_pos: Optional[Curve] = None
    reference_temperature_K: Optional[float] = None
    activation_energy_rate_neg_J_mol: Optional[float] = None
    activation_energy_rate_pos_J_mol: Optional[float] = None
    activation_energy_diffusivity_neg_J_mol: Optional[float] = None
    activation_energy_diffusivity_pos_J_mol: Optional[float] = None
    activation_energy_diffusivity_e_J_mol: Optional[float] = None
    activation_energy_conductivity_e_J_mol: Optional[float] = None

    def __post_init__(self) -> None:
        _check_positive(self)
        self._check_curves_and_temperature()
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "source" or f.name in _OPTIONAL:
                continue
            if f.name in ("transference_number",):
                if not 0.0 <= v < 1.0:
                    raise ValueError(f"{f.name}: expected a value in [0, 1), got {v}")
            elif f.name == "porosity_sep":   # 1: a separator without solid (PyBaMM's Marquis 2019)
                if not 0.0 < v <= 1.0:
                    raise ValueError(f"{f.name}: expected a value in (0, 1], got {v}")
            elif f.name.startswith("theta_") or f.name in ("porosity_neg", "porosity_pos",
                                                           "solid_fraction_neg", "solid_fraction_pos"):
                if not 0.0 < v < 1.0:
                    raise ValueError(f"{f.name}: expected a value in (0, 1), got {v}")
            elif f.name == "bruggeman":
                if v < 0:
                    raise ValueError(f"{f.name}: expected >= 0, got {v}")
            elif v <= 0:
                raise ValueError(f"{f.name}: expected a positive value, got {v}")
        if self.v_min_V >= self.v_max_V:
            raise ValueError(f"v_min_V: must be below v_max_V ({self.v_min_V} >= {self.v_max_V})")
        if self.theta_neg_100pct <= self.theta_neg_0pct:
            raise ValueError("theta_neg_100pct: must exceed theta_neg_0pct")

    def replace(self, **changes) -> "CellParameters":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def _check_curves_and_temperature(self) -> None:
        for name, _, _ in CURVE_SLOTS:
            v = getattr(self, name)
            if v is not None and not isinstance(v, Curve):
                raise TypeError(f"{name}: expected a Curve or None, got {type(v).__name__}")
        lo_n, hi_n = sorted((self.theta_neg_0pct, self.theta_neg_100pct))
        lo_p, hi_p = sorted((self.theta_pos_0pct, self.theta_pos_100pct))
        check_covers(self.ocp_neg, lo_n, hi_n, "the anode's stoichiometry window (theta_neg_0pct .. theta_neg_100pct)")
        check_covers(self.ocp_pos, lo_p, hi_p, "the cathode's stoichiometry window (theta_pos_0pct .. theta_pos_100pct)")
        for name in ("conductivity_e", "diffusivity_e", "diffusivity_neg", "diffusivity_pos"):
            c = getattr(self, name)
            if c is not None and not np.all(c.y > 0.0):
                raise ValueError(f"{name}: a conductivity or diffusivity table must be positive everywhere")
        for e, _ in ARRHENIUS:
            v = getattr(self, e)
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v)):
                raise ValueError(f"{e}: expected a finite number of J/mol or None, got {v!r}")
        t_ref = self.reference_temperature_K
        if t_ref is None:
            return
        if isinstance(t_ref, bool) or not isinstance(t_ref, (int, float)) or not (t_ref > 0 and math.isfinite(t_ref)):
            raise ValueError(f"reference_temperature_K: expected a positive temperature or None, got {t_ref!r}")
        if self.temperature_K != t_ref:
            missing = [e for e, prop in ARRHENIUS if getattr(self, e) is None
                       and not (prop == "conductivity_e" and self.conductivity_e is None)]
            if missing:
                raise ValueError(
                    f"temperature_K: {self.temperature_K:g} K differs from reference_temperature_K "
                    f"{t_ref:g} K, but no activation energy is known for {', '.join(missing)}: give them "
                    f"(J/mol; 0 for a temperature-independent property), or keep temperature_K at the reference")

    def arrhenius_factor(self, prop: str) -> float:
        """exp(E_a / R (1/T_ref - 1/T)) of property ``prop`` (a field :data:`ARRHENIUS` names), 1 at T_ref."""
        for e, p in ARRHENIUS:
            if p == prop:
                t_ref, ea = self.reference_temperature_K, getattr(self, e)
                if t_ref is None or self.temperature_K == t_ref or ea is None:
                    return 1.0
                return math.exp(ea / R_GAS * (1.0 / t_ref - 1.0 / self.temperature_K))
        raise KeyError(f"prop: no Arrhenius factor for {prop!r}; one of {[p for _, p in ARRHENIUS]}")

    @property
    def capacity_neg_Ah(self) -> float:
        """Lithium capacity of the whole anode between stoichiometry 0 and 1 [Ah]."""
        return (self.solid_fraction_neg * self.length_neg_m * self.area_m2 * self.conc_max_neg_mol_m3
                * 96485.33212 / 3600.0)

    @property
    def capacity_window_Ah(self) -> float:
        """Charge between 0 % and 100 % SOC at equilibrium [Ah]."""
        return self.capacity_neg_Ah * (self.theta_neg_100pct - self.theta_neg_0pct)


@dataclass(frozen=True, repr=False)   # the short repr of _ShortRepr
class SEIParameters(_ShortRepr):
    """Anode solvent-reduction side reaction (Moura 2011 eqs. 2.22-2.27, Table D.1).

    ``equilibrium_potential_V`` is U_s,ref in the Tafel overpotential; with Table D.1's 0.4 V the
    exchange current is 1.5e-6 or 4e-8 A/m^2 (not PyBaMM's 0 V convention, which is about
    exp(0.5 F 0.4 / RT) ~ 2.4e3 times faster at equal overpotential).
    """

    exchange_current_A_m2: float
    equilibrium_potential_V: float
    molar_mass_kg_mol: float
    density_kg_m3: float
    conductivity_S_m: float
    resistance_sei_ohm_m2: float
    source: str = ""

    def __post_init__(self) -> None:
        _check_positive(self)
        if self.exchange_current_A_m2 < 0:
            raise ValueError(f"exchange_current_A_m2: expected >= 0, got {self.exchange_current_A_m2}")
        if self.resistance_sei_ohm_m2 < 0:
            raise ValueError(f"resistance_sei_ohm_m2: expected >= 0, got {self.resistance_sei_ohm_m2}")
        for name in ("molar_mass_kg_mol", "density_kg_m3", "conductivity_S_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name}: expected a positive value, got {getattr(self, name)}")

    def replace(self, **changes) -> "SEIParameters":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


# (C field name, source object, source attribute) in the order of csrc/dfn/model/model.h
PACK_ORDER: tuple[tuple[str, str, str], ...] = (
    ("L_n", "cell", "length_neg_m"), ("L_s", "cell", "length_sep_m"), ("L_p", "cell", "length_pos_m"),
    ("R_n", "cell", "radius_neg_m"), ("R_p", "cell", "radius_pos_m"),
    ("cmax_n", "cell", "conc_max_neg_mol_m3"), ("cmax_p", "cell", "conc_max_pos_mol_m3"),
    ("D1_n", "cell", "diffusivity_neg_m2_s"), ("D1_p", "cell", "diffusivity_pos_m2_s"),
    ("D2", "cell", "diffusivity_e_m2_s"),
    ("eps1_n", "cell", "solid_fraction_neg"), ("eps1_p", "cell", "solid_fraction_pos"),
    ("eps2_n", "cell", "porosity_neg"), ("eps2_s", "cell", "porosity_sep"), ("eps2_p", "cell", "porosity_pos"),
    ("sigma_n", "cell", "conductivity_neg_S_m"), ("sigma_p", "cell", "conductivity_pos_S_m"),
    ("area", "cell", "area_m2"), ("a_n", "cell", "surface_area_neg_1_m"), ("a_p", "cell", "surface_area_pos_1_m"),
    ("alpha", "cell", "transfer_coefficient"), ("brug", "cell", "bruggeman"),
    ("k_n", "cell", "rate_constant_neg"), ("k_p", "cell", "rate_constant_pos"),
    ("t_plus", "cell", "transference_number"), ("T", "cell", "temperature_K"),
    ("ce0", "cell", "conc_e_init_mol_m3"),
    ("theta_n0", "cell", "theta_neg_0pct"), ("theta_n100", "cell", "theta_neg_100pct"),
    ("theta_p0", "cell", "theta_pos_0pct"), ("theta_p100", "cell", "theta_pos_100pct"),
    ("i0s", "sei", "exchange_current_A_m2"), ("U_sref", "sei", "equilibrium_potential_V"),
    ("M_P", "sei", "molar_mass_kg_mol"), ("rho_P", "sei", "density_kg_m3"),
    ("kappa_P", "sei", "conductivity_S_m"), ("R_SEI", "sei", "resistance_sei_ohm_m2"),
)


def pack(cell: CellParameters, sei: SEIParameters) -> np.ndarray:
    """The parameters as the flat float64 array the C kernel unpacks (order: :data:`PACK_ORDER`)."""
    if not isinstance(cell, CellParameters):
        raise TypeError(f"cell: expected CellParameters, got {type(cell).__name__}")
    if not isinstance(sei, SEIParameters):
        raise TypeError(f"sei: expected SEIParameters, got {type(sei).__name__}")
    src = {"cell": cell, "sei": sei}
    scaled = {prop for _, prop in ARRHENIUS}
    head = np.array([float(getattr(src[o], a)) * (cell.arrhenius_factor(a) if o == "cell" and a in scaled else 1.0)
                     for _, o, a in PACK_ORDER], dtype=np.float64)
    if all(getattr(cell, name) is None for name, _, _ in CURVE_SLOTS):
        return head   # the built-in curves: the scalar layout alone
    # a property's table carries the factor of its scalar (diffusivity_e -> diffusivity_e_m2_s)
    scale = {name: cell.arrhenius_factor(next(p for p in scaled if p == name or p == f"{name}_m2_s"))
             for name, _, _ in CURVE_SLOTS if not name.startswith("ocp")}
    tail = [getattr(cell, name).packed(scale.get(name, 1.0)) if getattr(cell, name) is not None
            else np.zeros(4) for name, _, _ in CURVE_SLOTS]
    return np.concatenate([head, *tail])
