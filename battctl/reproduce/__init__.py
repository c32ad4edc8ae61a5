"""``battctl reproduce``: every thesis study as a node of a DAG, cached by content hash, and one report.

* :mod:`battctl.reproduce.dag` -- nodes, keys, the artefact store, the runner (process pool, serial, Dask);
* :mod:`battctl.reproduce.nodes` -- the studies as nodes, with quick and full parameters;
* :mod:`battctl.reproduce.rows`, :mod:`~battctl.reproduce.figures`, :mod:`~battctl.reproduce.report` -- the
  report beside the thesis's values;
* :mod:`battctl.reproduce.gallery` -- the README's gallery: a few of the report's figures and their manifest
  (``battctl reproduce --quick --gallery docs/gallery``).

``reproduce(out, quick=True)`` runs (or loads) every node into ``out/cache/``, logs each node's wall time
and status to ``out/run_log.json`` and writes ``out/report/index.html`` and ``index.md``.
"""
from __future__ import annotations

import os
from typing import Optional

from .dag import DAG, Node, RunResult, Store, run

__all__ = ["DAG", "Node", "RunResult", "Store", "reproduce", "run"]


def reproduce(out: os.PathLike, quick: bool = True, *, executor: str = "process", dask: Optional[str] = None,
              progress: bool = True, overrides: Optional[dict] = None, report: bool = True) -> RunResult:
    """Run the whole reproduction into ``out`` and write its report.

    Parameters
    ----------
    out : path
        Output folder: ``cache/`` (artefacts by key), ``run_log.json``, ``report/``.
    quick : bool
        Coarse sizes (minutes on 2 cores) or the thesis's.
    executor : {"process", "serial"}
        Independent nodes on a process pool or one after the other (:func:`battctl.reproduce.dag.run`).
    dask : str, optional
        A Dask scheduler address; nodes go to a ``distributed.Client`` on it.
    progress : bool
        A bar over the nodes.
    overrides : dict, optional
        Node name -> parameter updates (:func:`battctl.reproduce.nodes.build_dag`).
    report : bool
        Write the report (False: only run the nodes).

    Returns
    -------
    RunResult
    """
    from pathlib import Path

    from .._validate import as_bool, as_path
    from .nodes import build_dag

    root = as_path(out, "out")
    if root is None:
        raise TypeError("out: expected a folder path, got None")
    quick = as_bool(quick, "quick")
    dag = build_dag(quick, overrides)
    res = run(dag, Store(Path(root) / "cache"), executor=executor, dask=dask, progress=progress,
              log_path=Path(root) / "run_log.json")
    if as_bool(report, "report"):
        from .report import write_report

        write_report(res.artefacts, res.log, Path(root), mode="quick" if quick else "full", wall_s=res.wall_s)
    return res
