"""Thesis Chapter 4 end to end: Table 4.1, the delay share, the 1C discharge case, the alternative maps.

The control model is :class:`battctl.switching.model.SwitchedCells` on the ECM identified from
the DFN (:func:`battctl.cell.identify.default_ecm`) and the film map built from the DFN
(:func:`battctl.aging.build.default_film_map`); the full model is :class:`battctl.cell.parallel.ParallelCells`,
N DFN cells behind switches with the exact current split.  Every schedule is designed on the
control model and then replayed, switch configuration by switch configuration, on the full model.

Schemes (thesis Section 4.4, 1C pack charge from SOC 0.1 to 0.95, 10-s steps, 150 min horizon):

* standard: every switch closed from the start until every cell reaches the target, then open
  (the cells then "remain idle at 0.95 SOC");
* DDP: the optimal schedule of eqs. 4.1-4.10 from the initial state (nearest-grid policy);
* heuristic: the Fig. 4.4 rule extracted by procedure from the optimal trajectories of a family of
  initial states (:func:`battctl.switching.heuristic.extract_rule`), started at the last possible time;
* delayed standard (for the share of the reduction due to delaying the charge): every switch open
  until the last possible step, then all closed -- the standard scheme shifted to the end.

Equal terminal conditions: every scheme ends with every cell at the target SOC.  The DDP uses a hard
terminal condition (``Ch4Options.terminal = "hard"``: grid states that cannot reach the target within
1e-6 are infeasible); eq. 4.1's soft penalty with alpha_N = 1e3 let the optimum stop one grid node
short of 0.95 and count the missing charge as saved film (``terminal="soft"`` keeps that reading).
Each table reports the largest terminal miss.

Film buildup is reported as film resistance, delta R_film = sum_j delta_film,j / kappa_P [Ohm m^2]
(eq. 2.22's film term), summed over the cells, in SI and in the thesis's convention: Table D.1 prints
M_P = 73000 where the SI molar mass is 0.073 kg/mol (10^6 on delta) and Table 4.1 is printed in
"mOhm/m^2" (10^3), so a thesis number is :data:`THESIS_FILM_FACTOR` x the SI value in Ohm m^2.

Discharge (Figs. 4.8-4.9).  The thesis: "The problem is formulated exactly as before, except now we
apply a 2.3A discharge current input" (Sec. 4.4.4).  Our reading: the same objective (eq. 4.1),
dynamics, constraints and terminal condition, with +2.3 A; the target is SOC 0.1 (the charge case's
start, symmetric) and the horizon is exactly the time the load needs to take both cells from
``soc0`` to it.  A load's current must be delivered, and with that horizon and the hard terminal
condition every step must carry it (waiting leaves charge the horizon can no longer remove).

Thesis numbers are in :data:`THESIS` (from ``docs/TARGETS.md``, Table 4.1 and Sections 4.4.3-4.4.5).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .._validate import as_array, as_bool, as_choice, as_float, as_instance, as_positive_int
from .._wording import signed_saving
from ..cell.ecm import CellECM
from ..cell.options import DFNOptions, Mesh
from .cases import VARIANTS, CellCase
from .ddp import DDPSolution, DDPSolver, soc_grid
from .heuristic import HeuristicRule, extract_rule
from .model import NM, SwitchedCells, Trajectory, simulate_schedule

#: The thesis's numbers (Table 4.1 in "mOhm/m^2" as printed; reductions in %).
THESIS = {
    "control_film": {"standard": 3.20, "ddp": 1.55, "heuristic": 1.56},
    "full_film": {"standard": 2.95, "ddp": 1.49, "heuristic": 1.51},
    "control_reduction_pct": {"standard": 0.0, "ddp": 51.8, "heuristic": 51.2},
    "full_reduction_pct": {"standard": 0.0, "ddp": 49.5, "heuristic": 48.7},
    "error_pct": {"standard": 8.47, "ddp": 4.03, "heuristic": 3.31},
    "delay_share_pct": 48.0,
    "map_a_reduction_pct": 53.0,
    "map_a": "cells charged one after the other",
    "map_b": "equal charging optimal (no concave region); delaying still helps",
    "discharge": "equalise, discharge together, split below about SOC 0.6",
}

SCHEMES = ("standard", "ddp", "heuristic")

#: A thesis Table 4.1 number per SI Ohm m^2 of film resistance (10^6 from M_P = 73000, 10^3 from "milli").
THESIS_FILM_FACTOR = 1e9



def delay_share(standard: float, ddp: float, delayed: float) -> float:
    """Share [%] of the DDP's film saving that delaying the standard charge alone gives (NaN: no saving)."""
    gain = standard - ddp
    return 100.0 * (standard - delayed) / gain if gain > 0 else float("nan")


def soc_gap(trajectory) -> float:
    """Largest SOC difference between the cells along a trajectory."""
    z = trajectory.soc
    return float(np.max(z.max(axis=1) - z.min(axis=1)))

@dataclass(frozen=True)
class Ch4Options:
    """Sizes of the Chapter 4 experiments (validated).  Defaults are the thesis's sizes.

    Parameters
    ----------
    soc_step : float
        DDP grid spacing.  Default 1/720 (721 x 721 states): one cell carrying the 1C pack current
        for 10 s moves exactly two nodes and two cells sharing it equally one node, so the
        schedules DDP compares land on grid nodes and the grid problem is exact for them (on the
        benchmark's 0.002 grid, which the step does not divide, interpolation error made the
        nearest-grid DDP schedule 2 % worse than the delayed standard charge).
    horizon_steps : int
        Charge horizon (900 steps of 10 s = 150 min: 50 min of waiting + 100 min of charging).
    dt_s : float
        Control step [s].
    c_rate : float
        Pack current magnitude in C-rates of one cell (thesis: 1C = 2.3 A).
    soc0 : tuple
        Initial SOC of each cell.
    family : int
        Initial states per axis, over [0.1, 0.6], whose optimal trajectories the heuristic is
        extracted from (``family`` ** 2 states).
    dfn : DFNOptions
        Mesh and tolerances of the full model (the parallel cells run on IDA:
        :class:`battctl.cell.parallel.ParallelCells`).
    terminal : {"hard", "soft"}
        Terminal condition of the DDP (see the module docstring; "soft" is eq. 4.1 with alpha_N = 1e3).
    progress : bool
        Show bars on the DDP solves and the study loops (:mod:`battctl._progress`: shown on a terminal
        or with ``BATTCTL_PROGRESS=1``, hidden by ``False`` or ``BATTCTL_PROGRESS=0``).
    """

    soc_step: float = 1.0 / 720.0
    horizon_steps: int = 900
    dt_s: float = 10.0
    c_rate: float = 1.0
    soc0: tuple = (0.1, 0.1)
    family: int = 6
    dfn: DFNOptions = field(default_factory=lambda: DFNOptions(integrator="ida"))
    terminal: str = "hard"
    progress: bool = True

    def __post_init__(self) -> None:
        soc_grid(as_float(self.soc_step, "soc_step", lo=1e-6, hi=0.1))
        as_positive_int(self.horizon_steps, "horizon_steps")
        as_float(self.dt_s, "dt_s", lo=0.0, lo_open=True)
        as_float(self.c_rate, "c_rate", lo=0.0, lo_open=True, hi=5.0)
        as_positive_int(self.family, "family")
        as_array(self.soc0, "soc0", shape=(2,), lo=0.0, hi=1.0)
        as_instance(self.dfn, DFNOptions, "dfn")
        as_choice(self.terminal, ("hard", "soft"), "terminal")
        as_bool(self.progress, "progress")

    @classmethod
    def quick(cls) -> "Ch4Options":
        """Coarse sizes for tests and the demo (seconds): 20-s steps over the same 150 min, the
        1/360 grid (exact for those steps, as above), a 3 x 3 family and a 6-node DFN."""
        return cls(soc_step=1.0 / 360.0, dt_s=20.0, horizon_steps=450, family=3,
                   dfn=DFNOptions(mesh=Mesh(6, 4, 6, 6, 6), integrator="ida"))


def _options(options: Optional["Ch4Options"]) -> "Ch4Options":
    """``options``, validated (None: the thesis's sizes)."""
    return Ch4Options() if options is None else as_instance(options, Ch4Options, "options")


def _sei(variant: str):
    from ..params import SEI_BASHASH2011, SEI_RAMADASS2004

    return SEI_BASHASH2011 if variant == "bashash2011" else SEI_RAMADASS2004


def default_cell() -> CellECM:
    """The ECM identified from the default DFN (shipped with battctl)."""
    from ..cell.identify import default_ecm

    return default_ecm()


def control_pack(variant: str = "dfn", *, cell: Optional[CellECM] = None, n_cells: int = 2, dt_s: float = 10.0,
                 case: Optional[CellCase] = None, **kwargs) -> SwitchedCells:
    """The control model of Chapter 4 on the DFN-built film map ``variant`` ("dfn", "no_rest_discharge"
    = Fig. 4.10(a), "bashash2011" = Fig. 4.10(b)), of the default cell or of ``case`` (its ECM and
    maps; ``cell`` must then be left unset); ``kwargs`` go to :class:`SwitchedCells`."""
    from ..aging.build import default_film_map

    as_choice(variant, VARIANTS, "variant")
    as_instance(case, CellCase, "case", optional=True)
    if case is not None:
        if cell is not None:
            raise ValueError("cell: a case brings its own ECM; leave cell unset")
        ecm, fmap = case.ecm, case.film_map(variant)
    else:
        ecm, fmap = (cell if cell is not None else default_cell()), default_film_map(variant)
    # eq. 4.6's soft voltage limits are the cell's own window (Table 2.1's 2.0-3.6 V for the thesis's cell)
    kwargs.setdefault("voltage_limits_V", (ecm.v_min_V, ecm.v_max_V))
    return SwitchedCells(ecm, fmap, n_cells=n_cells, dt_s=dt_s, **kwargs)


def _terminal(options: "Ch4Options") -> dict:
    return {"terminal": options.terminal}


def pack_current(pack: SwitchedCells, options: Ch4Options, sign: float = -1.0, steps: Optional[int] = None):
    """Constant pack current of the horizon [A] (sign -1: charge)."""
    n = options.horizon_steps if steps is None else steps
    return np.full(n, sign * options.c_rate * pack.cell.capacity_Ah)


def standard(pack: SwitchedCells, soc0, i0) -> Trajectory:
    """Every switch closed until every cell reaches the target, then open."""
    full = pack.n_configs - 1
    return simulate_schedule(pack, soc0, i0, policy=lambda k, z: 0 if np.all(z >= pack.soc_target - 1e-9) else full)


def delayed_standard(pack: SwitchedCells, soc0, i0) -> Trajectory:
    """The standard scheme started at the last possible step (the delay alone, no unequal charging)."""
    q = pack.cell.capacity_Ah * 3600.0
    need = np.clip(pack.soc_target - np.asarray(soc0, dtype=float), 0.0, None).sum() * q
    steps = int(np.ceil(need / (abs(float(i0[0])) * pack.dt_s) - 1e-9))
    start = len(i0) - steps
    full = pack.n_configs - 1
    return simulate_schedule(pack, soc0, i0, policy=lambda k, z: 0 if k < start or np.all(
        z >= pack.soc_target - 1e-9) else full)


def film_resistance_ohm_m2(film_m: float, variant: str = "dfn") -> float:
    """Film resistance of a film thickness [m]: delta / kappa_P [Ohm m^2]."""
    return float(film_m) / _sei(variant).conductivity_S_m


def run_full(trajectory: Trajectory, pack_current_A, *, model=None, dfn: Optional[DFNOptions] = None,
             variant: str = "dfn", case: Optional[CellCase] = None):
    """Replay a control-model schedule on N DFN cells behind switches; returns the ParallelResult.

    The pack current is applied in steps where some switch is closed (0 where all are open).  The
    DFN is ``model``, else that of ``case``, else the thesis's cell with the variant's SEI set.
    """
    from ..cell.dfn import DFN
    from ..cell.parallel import ParallelCells
    from ..params import A123_MOURA2011

    as_instance(trajectory, Trajectory, "trajectory")
    as_instance(model, DFN, "model", optional=True)
    as_choice(variant, VARIANTS, "variant")
    as_instance(case, CellCase, "case", optional=True)
    i_pack = as_array(pack_current_A, "pack_current_A", ndim=1, shape=(trajectory.config.size,))
    opts = DFNOptions(integrator="ida") if dfn is None else as_instance(dfn, DFNOptions, "dfn")
    if model is None and case is not None:
        model = case.dfn(variant, opts)
    if model is None:
        model = DFN(A123_MOURA2011, _sei(variant), opts)
    cfg = np.asarray(trajectory.config)
    i0 = np.where(cfg != 0, i_pack, 0.0)
    pp = ParallelCells(model, trajectory.soc.shape[1])
    pp.rest_at(trajectory.soc[0])
    dt = float(trajectory.time_s[1] - trajectory.time_s[0])
    return pp.run(i0, cfg, dt, v_min_V=float("nan"), v_max_V=float("nan"))


@dataclass(eq=False)
class Table41:
    """Table 4.1 reproduced, with the delay share and the thesis's numbers beside.

    Attributes
    ----------
    control_ohm_m2, full_ohm_m2 : dict scheme -> film resistance grown [Ohm m^2] (sum over cells);
        ``full_ohm_m2`` is empty when the full model was not run
    trajectories : dict scheme -> control-model Trajectory; ``full`` : dict scheme -> ParallelResult
    delayed_ohm_m2 : film of the delayed standard scheme on the control model
    solution : the DDPSolution; rule : the extracted HeuristicRule
    """

    control_ohm_m2: dict
    full_ohm_m2: dict
    trajectories: dict
    full: dict
    delayed_ohm_m2: float
    solution: DDPSolution
    rule: HeuristicRule
    seconds: dict = field(default_factory=dict)
    label: str = "k_n x 1"

    def to_pandas(self):
        """One row per scheme: films grown on the control and full models [Ohm m^2] and their
        reductions against the standard scheme [%] (the full model's are NaN when it was not run)."""
        from .._frames import scheme_table

        return scheme_table({s: self.control_ohm_m2[s] for s in SCHEMES}, self.full_ohm_m2)

    def plot(self, ax=None):
        """Bars of each scheme's film resistance grown [Ohm m^2], control model and (if run) full model."""
        from .._frames import label, new_axes

        ax = new_axes(ax)
        df = self.to_pandas()
        x = np.arange(len(df))
        ax.bar(x - 0.2, df["control_ohm_m2"], 0.4, label="control model")
        if self.full_ohm_m2:
            ax.bar(x + 0.2, df["full_ohm_m2"], 0.4, label="full DFN model")
        ax.set_xticks(x, list(df.index))
        return label(ax, "scheme", "film resistance grown [Ohm m^2]", legend=bool(self.full_ohm_m2))

    def reduction_pct(self, which: str = "control") -> dict:
        """Film reduction of each scheme against the standard one [%] on ``which`` model."""
        if which not in ("control", "full"):
            raise ValueError(f"which: expected 'control' or 'full', got {which!r}")
        d = self.control_ohm_m2 if which == "control" else self.full_ohm_m2
        if not d:
            raise ValueError("which: the full model was not run (table_4_1(..., full_model=True))")
        return {s: 100.0 * (1.0 - d[s] / d["standard"]) for s in SCHEMES}

    def error_pct(self) -> dict:
        """abs(control - full) / full per scheme [%] (the thesis's "control vs full error")."""
        if not self.full_ohm_m2:
            raise ValueError("the full model was not run (table_4_1(..., full_model=True))")
        return {s: 100.0 * abs(self.control_ohm_m2[s] - self.full_ohm_m2[s]) / self.full_ohm_m2[s] for s in SCHEMES}

    @property
    def final_soc(self) -> dict:
        """scheme -> final SOC of each cell on the control model."""
        return {s: t.soc[-1].copy() for s, t in self.trajectories.items()}

    @property
    def terminal_miss(self) -> float:
        """Largest abs(final SOC - target) over the schemes and cells (control model)."""
        target = self.solution.pack.soc_target
        return float(max(np.max(np.abs(z - target)) for z in self.final_soc.values()))

    @property
    def delay_share_pct(self) -> float:
        """Share of the DDP reduction obtained by delaying the standard charge alone [%]."""
        c = self.control_ohm_m2
        return delay_share(c["standard"], c["ddp"], self.delayed_ohm_m2)

    @property
    def max_soc_gap(self) -> float:
        """Largest SOC difference between the cells along the DDP trajectory."""
        return soc_gap(self.trajectories["ddp"])

    @property
    def both_closed_fraction(self) -> float:
        """Share of the DDP's charging steps with every switch closed."""
        c = self.trajectories["ddp"].config
        full = self.solution.pack.n_configs - 1
        return float(np.mean(c[c != 0] == full)) if np.any(c != 0) else 0.0

    def lines(self) -> list[str]:
        """The table as text: SI and the thesis's convention side by side, the thesis beside."""
        rc = self.reduction_pct("control")
        full = bool(self.full_ohm_m2)
        rf = self.reduction_pct("full") if full else {}
        e = self.error_pct() if full else {}
        T = THESIS
        F = THESIS_FILM_FACTOR
        out = [f"Table 4.1 ({self.label}); film resistance grown, SI [Ohm m^2] and thesis convention "
               f"[mOhm m^2, M_P = 73000] = {F:g} x SI",
               "scheme     control SI   (thesis conv.)  red.   | full SI      (thesis conv.)  red.   error  "
               "|| thesis: control, full (red.), error"]
        for s in SCHEMES:
            c = self.control_ohm_m2[s]
            fc = (f"{self.full_ohm_m2[s]:.4e} ({self.full_ohm_m2[s] * F:6.3f})   {rf[s]:5.1f} % {e[s]:5.2f} %"
                  if full else "not run" + " " * 37)
            out.append(f"{s:<10} {c:.4e} ({c * F:6.3f})   {rc[s]:5.1f} % | {fc} || "
                       f"{T['control_film'][s]:.2f}, {T['full_film'][s]:.2f} ({T['control_reduction_pct'][s]:.1f} / "
                       f"{T['full_reduction_pct'][s]:.1f} %), {T['error_pct'][s]:.2f} %")
        ds = self.delay_share_pct
        out.append(f"share of the DDP reduction due to delaying the charge: {ds:.1f} % (thesis "
                   f"{T['delay_share_pct']:.0f} %); the rest, {100 - ds:.1f} %, from unequal charging")
        out.append(f"every scheme ends within {self.terminal_miss:.1e} SOC of the target "
                   f"{self.solution.pack.soc_target}; DDP: largest SOC gap {self.max_soc_gap:.2f}, every switch "
                   f"closed in {100 * self.both_closed_fraction:.0f} % of charging steps")
        return out


def _family(options: Ch4Options) -> np.ndarray:
    g = np.linspace(0.1, 0.6, options.family) if options.family > 1 else np.array([0.1])
    return np.array([(a, b) for a in g for b in g])


def table_4_1(options: Optional[Ch4Options] = None, *, cell: Optional[CellECM] = None, full_model: bool = True,
              variant: str = "dfn", case: Optional[CellCase] = None) -> Table41:
    """Table 4.1: film buildup and reduction of the standard, DDP and heuristic schemes on the control
    model and (``full_model``) on the full model, for the default cell or ``case``."""
    import time

    from .._progress import bar

    options = _options(options)
    full_model = as_bool(full_model, "full_model")
    pack = control_pack(variant, cell=cell, dt_s=options.dt_s, case=case, **_terminal(options))
    i0 = pack_current(pack, options)
    t0 = time.perf_counter()
    sol = DDPSolver(pack, soc_grid(options.soc_step)).solve(i0, progress=options.progress)
    t1 = time.perf_counter()
    rule = extract_rule(sol, _family(options))
    t2 = time.perf_counter()
    trajs = {"standard": standard(pack, options.soc0, i0), "ddp": sol.simulate(options.soc0),
             "heuristic": rule.simulate(options.soc0, i0)}
    ctrl = {s: film_resistance_ohm_m2(t.total_film_growth_nm / NM, variant) for s, t in trajs.items()}
    delayed = film_resistance_ohm_m2(delayed_standard(pack, options.soc0, i0).total_film_growth_nm / NM, variant)
    full, full_film = {}, {}
    t3 = time.perf_counter()
    if full_model:
        for s in bar(SCHEMES, desc="full model", unit="run", progress=options.progress):
            r = run_full(trajs[s], i0, dfn=options.dfn, variant=variant, case=case)
            full[s] = r
            full_film[s] = film_resistance_ohm_m2(float(np.sum(r.film_growth_m)), variant)
    t4 = time.perf_counter()
    return Table41(ctrl, full_film, trajs, full, delayed, sol, rule,
                   {"ddp": t1 - t0, "rule": t2 - t1, "full_model": t4 - t3},
                   case.label if case is not None else "k_n x 1")


@dataclass(eq=False)
class DischargeCase:
    """Figs. 4.8-4.9: optimal 1C discharge trajectories from ``soc0`` and a family of initial states."""

    solution: DDPSolution
    trajectory: Trajectory
    family: dict
    full: Optional[object] = None
    standard: Optional[Trajectory] = None

    def to_xarray(self):
        """The optimal trajectory as a Dataset (:meth:`Trajectory.to_xarray`)."""
        return self.trajectory.to_xarray()

    def plot(self, ax=None):
        """The optimal trajectory's SOCs against time (:meth:`Trajectory.plot`)."""
        return self.trajectory.plot(ax)

    def split_soc(self, tol: float = 0.03) -> float:
        """Mean SOC at the first step where the cells' SOCs part by more than ``tol`` (NaN if never)."""
        d = np.abs(self.trajectory.soc[:, 0] - self.trajectory.soc[:, 1])
        k = np.nonzero(d > tol)[0]
        return float(self.trajectory.soc[k[0]].mean()) if len(k) else float("nan")

    @property
    def reduction_pct(self) -> float:
        """Film saved by the optimal discharge against both switches closed throughout [%]."""
        if self.standard is None:
            return float("nan")
        return 100.0 * (1.0 - self.trajectory.total_film_growth_nm / self.standard.total_film_growth_nm)

    @property
    def terminal_miss(self) -> float:
        """Largest abs(final SOC - target) of the optimal discharge."""
        return float(np.max(np.abs(self.trajectory.soc[-1] - self.solution.pack.soc_target)))

    def lines(self) -> list[str]:
        t = self.trajectory
        d = np.abs(t.soc[:, 0] - t.soc[:, 1])

        def fmt(z):
            return "(" + ", ".join(f"{float(v):.3f}" for v in z) + ")"

        zs = self.split_soc()
        part = "they never part by more than 0.03" if np.isnan(zs) else f"they part (> 0.03) at mean SOC {zs:.2f}"
        out = [f"1C discharge from {fmt(t.soc[0])}: cells within {d[:len(d) // 3].max():.3f} SOC of "
               f"each other over the first third; {part}; "
               f"end {fmt(t.soc[-1])} (miss {self.terminal_miss:.1e}); "
               + signed_saving(self.reduction_pct, "film {} % below", "film {} % above")
               + f" equal discharge | thesis: {THESIS['discharge']}"]
        if self.full is not None:
            f = self.full
            ctrl = film_resistance_ohm_m2(t.total_film_growth_nm / NM)
            full = film_resistance_ohm_m2(float(np.sum(f.film_growth_m)))
            out.append(f"  full model (2 DFN cells, same schedule): film {full:.4e} Ohm m^2 vs control "
                       f"{ctrl:.4e} ({100 * abs(ctrl - full) / full:.2f} % apart), end SOC {fmt(f.soc[-1])}")
        for z0, tr in self.family.items():
            out.append(f"  from {z0}: first 3 configs {tr.config[:3].tolist()}, SOC gap after 1/3 of the horizon "
                       f"{abs(tr.soc[len(tr.soc) // 3, 0] - tr.soc[len(tr.soc) // 3, 1]):.3f}")
        return out


def discharge_case(options: Optional[Ch4Options] = None, *, cell: Optional[CellECM] = None,
                   soc0=(0.95, 0.95), soc_final: float = 0.1, full_model: bool = False,
                   case: Optional[CellCase] = None) -> DischargeCase:
    """Optimal 1C discharge from ``soc0`` to ``soc_final`` (see the module docstring); ``options``
    gives the grid, step, C-rate and terminal condition (its ``soc0`` and horizon are not used)."""
    options = _options(options)
    soc0 = tuple(float(z) for z in as_array(soc0, "soc0", shape=(2,), lo=0.0, hi=1.0))
    full_model = as_bool(full_model, "full_model")
    soc_final = as_float(soc_final, "soc_final", lo=0.0, hi=1.0)
    # the soft reading keeps a penalty large enough that idling is never worth its film (one idle step
    # costs ~0.8 nm, against ~1e-3 nm of film saved)
    kw = {"terminal": "hard"} if options.terminal == "hard" else {"alpha_terminal": 1e5}
    base = control_pack("dfn", cell=cell, dt_s=options.dt_s, soc_target=soc_final, case=case, **kw)
    q = base.cell.capacity_Ah * 3600.0
    i = options.c_rate * base.cell.capacity_Ah
    steps = int(round((sum(soc0) - 2 * soc_final) * q / (i * options.dt_s)))
    if steps < 1:
        raise ValueError(f"soc0: {soc0} holds no charge above soc_final {soc_final} to discharge")
    i0 = np.full(steps, i)
    sol = DDPSolver(base, soc_grid(options.soc_step)).solve(i0, progress=options.progress)
    traj = sol.simulate(soc0)
    together = simulate_schedule(base, soc0, i0, configs=np.full(steps, base.n_configs - 1))
    fam = {}
    for z0 in ((0.95, 0.75), (0.85, 0.95), (0.7, 0.9)):
        need = (sum(z0) - 2 * soc_final) * q / (i * options.dt_s)
        if abs(need - round(need)) < 1e-6 and round(need) <= steps:
            # the family starts where the horizon's remaining steps remove exactly its charge
            fam[z0] = simulate_schedule(base, z0, i0[steps - int(round(need)):],
                                        policy=_shifted(sol, steps - int(round(need))))
    full = run_full(traj, i0, dfn=options.dfn, case=case) if full_model else None
    return DischargeCase(sol, traj, fam, full, together)


def _shifted(sol: DDPSolution, k0: int):
    from .ddp import NO_CONFIG

    def law(k, z):
        c = sol.config(k + k0, z)
        if c == NO_CONFIG:
            raise ValueError(f"soc0: no feasible configuration at step {k + k0} from {z}")
        return c
    return law


@dataclass(eq=False)
class AlternativeMap:
    """Fig. 4.11: the optimal 1C charge on an alternative map."""

    variant: str
    trajectory: Trajectory
    standard: Trajectory
    delayed: Trajectory

    @property
    def reduction_pct(self) -> float:
        return 100.0 * (1.0 - self.trajectory.total_film_growth_nm / self.standard.total_film_growth_nm)

    @property
    def delayed_reduction_pct(self) -> float:
        """Film saved by the delayed standard charge alone [%]."""
        return 100.0 * (1.0 - self.delayed.total_film_growth_nm / self.standard.total_film_growth_nm)

    @property
    def max_soc_gap(self) -> float:
        """Largest SOC difference between the cells along the optimal trajectory."""
        return float(np.max(np.abs(self.trajectory.soc[:, 0] - self.trajectory.soc[:, 1])))

    @property
    def both_closed_fraction(self) -> float:
        """Share of the charging steps with both switches closed."""
        c = self.trajectory.config
        return float(np.mean(c[c != 0] == 3)) if np.any(c != 0) else 0.0

    def to_pandas(self):
        """One row per schedule (index ``schedule``: optimal, standard, delayed): the film grown on all
        cells [nm] and its reduction against the standard charge [%]."""
        from .._frames import frame

        trajs = {"optimal": self.trajectory, "standard": self.standard, "delayed": self.delayed}
        film = np.array([t.total_film_growth_nm for t in trajs.values()])
        return frame({"film_growth_nm": film, "reduction_pct": 100.0 * (1.0 - film / film[1])},
                     ("schedule", list(trajs)))

    def plot(self, ax=None):
        """The optimal schedule's SOCs against time (:meth:`Trajectory.plot`)."""
        return self.trajectory.plot(ax)


def alternative_maps(options: Optional[Ch4Options] = None, *, cell: Optional[CellECM] = None,
                     case: Optional[CellCase] = None) -> dict:
    """Optimal 1C charges on Fig. 4.10(a) ("no_rest_discharge") and (b) ("bashash2011")."""
    options = _options(options)
    out = {}
    for v in ("no_rest_discharge", "bashash2011"):
        pack = control_pack(v, cell=cell, dt_s=options.dt_s, case=case, **_terminal(options))
        i0 = pack_current(pack, options)
        sol = DDPSolver(pack, soc_grid(options.soc_step)).solve(i0, progress=options.progress)
        out[v] = AlternativeMap(v, sol.simulate(options.soc0), standard(pack, options.soc0, i0),
                                delayed_standard(pack, options.soc0, i0))
    return out


def alternative_lines(maps: dict) -> list[str]:
    a, b = maps["no_rest_discharge"], maps["bashash2011"]
    return ["map (a) no growth at rest/discharge: DDP "
            + signed_saving(a.reduction_pct, "reduces film {} %", "adds {} % film")
            + ", both switches closed in "
            f"{100 * a.both_closed_fraction:.0f} % of charging steps, max SOC gap {a.max_soc_gap:.2f} (one cell at a "
            f"time saves at most 50 % where the rate rises with the charge current) | thesis: "
            f"-{THESIS['map_a_reduction_pct']:.0f} %, {THESIS['map_a']}",
            "map (b) Bashash 2011 set: DDP " + signed_saving(b.reduction_pct, "reduces film {} %", "adds {} % film")
            + ", delayed standard alone " + signed_saving(b.delayed_reduction_pct, "{} %", "adds {} %")
            + f", max SOC gap {b.max_soc_gap:.2f}, "
            f"both closed in {100 * b.both_closed_fraction:.0f} % of charging steps | thesis: {THESIS['map_b']}"]


__all__ = ["THESIS", "THESIS_FILM_FACTOR", "Ch4Options", "Table41", "DischargeCase", "AlternativeMap", "table_4_1",
           "discharge_case", "alternative_maps", "alternative_lines", "control_pack", "standard", "delayed_standard",
           "run_full", "film_resistance_ohm_m2"]
