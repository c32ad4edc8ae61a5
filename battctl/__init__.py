"""battctl: battery-health-conscious power management (after Moura 2011).

A Python package with a C core: the Doyle-Fuller-Newman cell model with SEI film growth
on SUNDIALS IDA, reduced models and degradation maps, the power-split PHEV, drive-cycle
Markov chains, and stochastic/deterministic dynamic programming.
"""
from __future__ import annotations

from .errors import Interrupted, SolverError  # noqa: F401  (imported first: the C module looks them up)
from . import _core  # noqa: F401
from ._threads import get_num_threads, set_num_threads
from .interp import GridInterpolator, interpn

__version__ = "0.1.0"

__all__ = [
    "SolverError",
    "Interrupted",
    "GridInterpolator",
    "interpn",
    "get_num_threads",
    "set_num_threads",
    "__version__",
]
