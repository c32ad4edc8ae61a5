"""Benchmark: DDP by full enumeration: two parallel cells (0.002-SOC grid, 900 steps of 10 s), and the
N-cell grids of :mod:`battctl.switching.ncells` (N = 3: 121^3 states, 150 steps of 60 s; N = 4: 41^4
states, 50 steps of 180 s), whose check line also reports the tables' and policy's memory."""
from __future__ import annotations

import numpy as np

from .runner import Case


def _setup(n_cells: int = 2, step: float = 0.002, steps: int = 900, dt_s: float = 10.0) -> dict:
    from battctl.aging.film_map import FilmMap
    from battctl.cell.ecm import CellECM
    from battctl.switching.ddp import DDPSolver, soc_grid
    from battctl.switching.model import SwitchedCells

    # a smooth synthetic cell and map of the thesis' shape; the kernel's cost does not depend
    # on the numbers, only on the grid and horizon
    soc = np.linspace(0.0, 1.0, 51)
    cur = np.linspace(-12.0, 12.0, 25)
    cell = CellECM(soc, 3.1 + 0.25 * soc, 0.010 + 0.004 * (1 - soc), 0.012 + 0.004 * (1 - soc), 2.3)
    z, i = np.meshgrid(soc, cur, indexing="ij")
    rate = 1e-13 * (np.sqrt(z + 0.01) + 4 * np.maximum(z - 0.6, 0) ** 2) * (1 + 0.1 * np.maximum(-i, 0) + 0.02 * i ** 2)
    pack = SwitchedCells(cell, FilmMap(soc, cur, rate), n_cells=n_cells, dt_s=dt_s)
    solver = DDPSolver(pack, soc_grid(step))
    i = -1.15 * n_cells  # the N-cell study's pack current: 0.5 C of the pack
    i0 = np.full(steps, i)
    tables = [solver.tables(i).as_dict()]
    return {"solver": solver, "pack": pack, "i0": i0, "tables": tables, "problem": solver.problem([i]),
            "steps": np.zeros(steps, dtype=np.int32), "terminal": solver.terminal()}


def _setup_n3() -> dict:
    return _setup(3, 1.0 / 120.0, 150, 60.0)


def _setup_n4() -> dict:
    return _setup(4, 1.0 / 40.0, 50, 180.0)


def _ours(inp):
    from battctl import _core
    from battctl._threads import get_num_threads

    return _core.ddp_backward(inp["problem"], inp["steps"], None, inp["terminal"], get_num_threads())


def _numpy(inp):
    from battctl.slow.ddp import backward

    s, p = inp["solver"], inp["pack"]
    return backward(s.shape, p.alpha_soc, p.alpha_voltage, inp["tables"], inp["steps"], inp["terminal"])


def _memory_check(ours, refs) -> str:
    v, pol = ours
    return (f"{v.size} states, policy {pol.nbytes / 2 ** 20:.0f} MB (tables: ncells.NCellResult.memory_bytes); finite V0 at "
            f"{int(np.isfinite(v).sum())} states; " + _check(ours, refs))


def _check(ours, refs) -> str:
    out = []
    for name, (v, pol) in refs.items():
        out.append(f"max |V0 - {name}| = {np.max(np.abs(ours[0] - v)):.1e}, policies differ at "
                   f"{int((ours[1] != pol).sum())} of {pol.size} entries")
    return "; ".join(out)


CASES = [
    Case("ddp", "DDP backward recursion, 2 cells, 501^2 states (0.002 SOC), 4 switch configurations, 900 steps",
         _setup, _ours, {"numpy twin (same recursion)": _numpy}, _check,
         target=">= 15x faster than its NumPy twin on one core, >= 1.8x on two threads (--scaling 2; issue 23)", repeats=3, ref_repeats=1, ref_warmup=False),
    Case("ddp_n3", "DDP backward recursion, 3 cells, 121^3 states (1/120 SOC), 8 configurations, 150 steps",
         _setup_n3, _ours, {"numpy twin (same recursion)": _numpy}, _memory_check,
         target="report time and memory per N (issue 20)", repeats=3, ref_repeats=1, ref_warmup=False),
    Case("ddp_n4", "DDP backward recursion, 4 cells, 41^4 states (1/40 SOC), 16 configurations, 50 steps",
         _setup_n4, _ours, {}, _memory_check,
         target="report time and memory per N (issue 20)", repeats=3),
]
