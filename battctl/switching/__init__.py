"""Chapter 4: switched parallel cells.

:mod:`~battctl.switching.model` is the control model (:class:`SwitchedCells`: ECM cells behind relay
switches, the film map as stage cost), :mod:`~battctl.switching.ddp` the deterministic DP by full
enumeration in C (:class:`DDPSolver`), :mod:`~battctl.switching.heuristic` the extracted feedback rule,
and :mod:`~battctl.switching.ch4` the studies (Table 4.1, the discharge case, the alternative maps)
with the full model, :class:`battctl.cell.parallel.ParallelCells`.  Why the results are what they are:
:mod:`~battctl.switching.curvature` (the map's curvature in current and in SOC),
:mod:`~battctl.switching.cases` (a cell with k_n scaled, its ECM and maps),
:mod:`~battctl.switching.sensitivity` (the k_n study), :mod:`~battctl.switching.ncells` (N = 2-4 cells) and
:mod:`~battctl.switching.study` (all of it: ``battctl study ch4``).
"""
from __future__ import annotations

from . import ch4, ncells, sensitivity
from .cases import CellCase, cell_case
from .curvature import current_curvature, plot_curvature
from .ddp import DDPSolution, DDPSolver, soc_grid
from .heuristic import HeuristicRule, extract_rule
from .model import SwitchedCells, Trajectory, simulate_schedule

__all__ = ["ch4", "ncells", "sensitivity", "CellCase", "cell_case", "current_curvature", "plot_curvature",
           "SwitchedCells", "Trajectory", "simulate_schedule", "DDPSolver", "DDPSolution", "soc_grid",
           "HeuristicRule", "extract_rule"]
