"""Chapter 3: health-conscious power management of the power-split PHEV.

:mod:`~battctl.phev.costs` holds the stage costs (eqs. 3.6-3.10, 3.22), :mod:`~battctl.phev.problem`
builds the SDP on the admissible sets and the drive-cycle chain (:func:`build_problem`),
:mod:`~battctl.phev.closed_loop` runs a policy on a speed trace in closed loop, in C, with the controller
at the actual state (:func:`simulate_policy`, :class:`PolicyController`),
:mod:`~battctl.phev.strategies` compares blending with CDCS and sweeps the energy price ratio, and
:mod:`~battctl.phev.plots` draws them.  :mod:`~battctl.phev.studies` holds Sec. 3.3's studies;
:mod:`~battctl.phev.tradeoff` the health-vs-energy Pareto sets of Secs. 3.4-3.5 (:func:`pareto`),
:mod:`~battctl.phev.table32` Table 3.2 (:func:`table_3_2`) and :mod:`~battctl.phev.health_plots` the
policies' structure (Figs. 3.16-3.21).
"""
from __future__ import annotations

from . import costs
from .closed_loop import LoopRecord, PolicyController, TripMetrics, running_cost_usd, simulate_policy, trip_metrics
from .tradeoff import ParetoSet, pareto, sensitivity
from .problem import CostSpec, PHEVGrid, PHEVProblem, build_problem
from .strategies import (StrategyComparison, beta_sweep, compare_strategies, generation_break_even,
                         long_trip_comparison, two_ftp72)
from .table32 import Table32, table_3_2

__all__ = ["costs", "CostSpec", "PHEVGrid", "PHEVProblem", "build_problem", "LoopRecord", "PolicyController",
           "TripMetrics", "running_cost_usd", "simulate_policy", "trip_metrics", "StrategyComparison", "beta_sweep",
           "compare_strategies", "generation_break_even", "long_trip_comparison", "two_ftp72", "ParetoSet", "pareto",
           "sensitivity", "Table32", "table_3_2"]
