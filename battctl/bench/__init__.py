"""Benchmark runner: ``python -m battctl.bench [CASE ...]`` (also ``battctl bench``).

Each case times battctl's kernel and one or more reference implementations (SciPy,
a NumPy twin of the same algorithm, PyBaMM) in one run: warm-up, several repeats with
the calls of all sides in alternation, median, and the ratio reference/ours.  Cases
live in modules ``battctl.bench.case_*``, each exposing a list ``CASES`` of :class:`Case`.
"""
from .runner import Case, discover, main, run_case  # noqa: F401
