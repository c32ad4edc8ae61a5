"""Benchmark: multilinear interpolation, 10^6 points on a 20^4 grid."""
from __future__ import annotations

import numpy as np

from .runner import Case


def _setup() -> dict:
    rng = np.random.default_rng(0)
    grids = tuple(np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 18)])) for _ in range(4))
    values = rng.standard_normal((20,) * 4)
    points = rng.uniform(0, 1, (1_000_000, 4))
    from battctl.interp import GridInterpolator

    return {"grids": grids, "values": values, "points": points,
            "ours": GridInterpolator(grids, values)}


def _ours(inp):
    return inp["ours"](inp["points"])


def _scipy(inp):
    from scipy.interpolate import RegularGridInterpolator

    return RegularGridInterpolator(inp["grids"], inp["values"], method="linear")(inp["points"])


def _numpy(inp):
    from battctl.slow.interp import interpn

    return interpn(inp["grids"], inp["values"], inp["points"])


def _check(ours, refs) -> str:
    return ", ".join(f"max |ours - {k}| = {np.max(np.abs(ours - v)):.1e}" for k, v in refs.items())


def _setup_uniform() -> dict:
    inp = _setup()
    grids = tuple(np.linspace(0, 1, 20) for _ in range(4))
    from battctl.interp import GridInterpolator

    inp.update(grids=grids, ours=GridInterpolator(grids, inp["values"]))
    return inp


CASES = [
    Case("interp4d", "interpolate 1e6 points on a non-uniform 20^4 grid", _setup, _ours,
         {"scipy RegularGridInterpolator": _scipy, "numpy twin": _numpy}, _check,
         target=">= 30x faster than RegularGridInterpolator on one core (issue 23)", repeats=7, ref_repeats=3),
    Case("interp4d_uniform", "interpolate 1e6 points on a uniform 20^4 grid", _setup_uniform, _ours,
         {"scipy RegularGridInterpolator": _scipy, "numpy twin": _numpy}, _check,
         target=">= 30x faster than RegularGridInterpolator on one core (issue 23)", repeats=7, ref_repeats=3),
]
