"""Cell models: the DFN with SEI growth (:mod:`battctl.cell.dfn`), its experiments and results, and
the equivalent-circuit model (:mod:`battctl.cell.ecm`)."""
from __future__ import annotations

from .dfn import DFN, Simulator, simulate
from .options import DFNOptions, Mesh
from .experiment import CC, CP, CV, Profile, Rest
from .pybamm_experiment import parse_experiment
from .ocp import ocp_neg, ocp_pos, ocv, soc_from_theta_neg, stoichiometry
from .results import DFNResult, Snapshot, StepResult

__all__ = ["DFN", "DFNOptions", "Mesh", "Simulator", "simulate", "CC", "CV", "CP", "Rest", "Profile", "DFNResult",
           "StepResult", "Snapshot", "ocv", "ocp_neg", "ocp_pos", "stoichiometry", "soc_from_theta_neg",
           "parse_experiment"]
