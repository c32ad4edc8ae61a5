"""What the benchmark numbers were measured on: the runner's header, and the thread pinning.

:func:`collect` gathers the CPU, the BLAS and OpenMP libraries loaded in the process (as
threadpoolctl reports them), the versions of NumPy, SciPy and PyBaMM, and the SUNDIALS that battctl
was built against; :func:`lines` formats it.  :func:`pinned` is the context every timed call of
the runner runs in: the BLAS and OpenMP pools limited to the runner's thread count.
"""
from __future__ import annotations

import contextlib
import importlib
import importlib.metadata
import os
import re
import subprocess
from typing import Any, Iterator, Optional


def cpu_model() -> str:
    """The CPU's model name, from ``/proc/cpuinfo`` (else ``lscpu``; ``"unknown"`` if neither says).

    Returns
    -------
    str
        For example ``"AMD EPYC"``.
    """
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    for line in out.splitlines():
        if line.lower().startswith("model name"):
            return line.split(":", 1)[1].strip()
    return "unknown"


def _version(dist: str) -> Optional[str]:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return None


def _loaded_sundials() -> list[str]:
    """File names of the SUNDIALS libraries mapped into this process (Linux; empty elsewhere)."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as fh:
            paths = {line.split()[-1] for line in fh if "libsundials_" in line}
    except OSError:
        return []
    return sorted(os.path.basename(p) for p in paths)


def _sundials() -> dict:
    from battctl import _core, ida_check

    libs = _loaded_sundials()
    ours = [n for n in libs if n.startswith("libsundials_ida.so")]
    pybamm_core = [n for n in libs if n.startswith("libsundials_core")]  # SUNDIALS >= 7 (pybammsolvers' own)
    return {"battctl_built_major": ida_check.sundials_major(), "battctl_klu": ida_check.have_klu(),
            "battctl_loaded": ours, "battctl_core": os.path.basename(_core.__file__),
            "pybamm_loaded": [re.sub(r"-[0-9a-f]{8}(?=\.so)", "", n) for n in pybamm_core]}


def _import_optional(names: tuple[str, ...]) -> None:
    """Load the libraries the references use, so that threadpoolctl sees their pools."""
    for name in names:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001 -- an optional reference that does not import is reported absent
            pass


def collect(threads: int, load: tuple[str, ...] = ("scipy.linalg", "pybamm")) -> dict[str, Any]:
    """The machine and library facts the runner prints before its cases (and writes into --json).

    Parameters
    ----------
    threads : int
        The runner's thread count: battctl's kernels and the BLAS/OpenMP pools of every timed call.
    load : tuple of str
        Modules imported first (when installed) so that the pools they bring are listed.

    Returns
    -------
    dict
        ``cpu``, ``logical_cores``, ``threads``, ``pinning`` (how the pools are limited),
        ``pools`` (one dict per BLAS/OpenMP library: internal_api, version, threading_layer,
        architecture, num_threads unpinned and inside the limits), ``versions`` and ``sundials``.
    """
    _import_optional(load)
    try:
        import threadpoolctl
    except ImportError:
        threadpoolctl = None
    pools = []
    pinning = "threadpoolctl missing: BLAS/OpenMP pools NOT pinned (pip install threadpoolctl)"
    if threadpoolctl is not None:
        pinning = f"threadpoolctl {threadpoolctl.__version__}: threadpool_limits({threads}) around every timed call"
        with threadpoolctl.threadpool_limits(threads):
            inside = {p["filepath"]: p["num_threads"] for p in threadpoolctl.threadpool_info()}
        for p in threadpoolctl.threadpool_info():
            pools.append({"user_api": p["user_api"], "internal_api": p["internal_api"],
                          "version": p.get("version"), "threading_layer": p.get("threading_layer"),
                          "architecture": p.get("architecture"), "num_threads": p["num_threads"],
                          "num_threads_pinned": inside.get(p["filepath"]),
                          "library": os.path.basename(p["filepath"]),
                          "package": os.path.basename(os.path.dirname(p["filepath"]))})
    versions = {d: _version(d) for d in ("numpy", "scipy", "pybamm", "pybammsolvers", "threadpoolctl")}
    return {"cpu": cpu_model(), "logical_cores": os.cpu_count(), "threads": threads, "pinning": pinning,
            "pools": pools, "versions": versions, "sundials": _sundials()}


def lines(header: dict[str, Any]) -> list[str]:
    """The header as the runner prints it, one fact per line.

    Parameters
    ----------
    header : dict
        What :func:`collect` returned.

    Returns
    -------
    list of str
    """
    out = [f"CPU: {header['cpu']}; {header['logical_cores']} logical cores",
           f"threads: {header['threads']} in battctl's kernels; {header['pinning']}"]
    for p in header["pools"]:
        facts = [f"{p['internal_api']} {p['version'] or '(version not reported)'} ({p['library']} from {p['package']})"]
        facts += [f"{label} {p[key]}" for label, key in (("threading", "threading_layer"), ("core type", "architecture"))
                  if p.get(key)]
        facts.append(f"num_threads {p['num_threads']} -> {p['num_threads_pinned']} when pinned")
        out.append(f"{p['user_api'].upper()}: " + ", ".join(facts))
    if not header["pools"]:
        out.append("BLAS: none reported (threadpoolctl missing or no BLAS loaded)")
    v = header["versions"]
    out.append("versions: " + ", ".join(f"{k} {v[k] or 'absent'}" for k in v))
    s = header["sundials"]
    loaded = ", ".join(s["battctl_loaded"]) or "not found in the process map"
    line = (f"SUNDIALS: battctl built against {s['battctl_built_major']}.x (KLU {'yes' if s['battctl_klu'] else 'no'}),"
            f" loads {loaded}")
    if s["pybamm_loaded"]:
        line += f"; PyBaMM's IDAKLU loads its own {', '.join(s['pybamm_loaded'])}"
    out.append(line)
    return out


@contextlib.contextmanager
def pinned(threads: int) -> Iterator[None]:
    """Limit the BLAS and OpenMP pools of every library loaded now to ``threads`` threads.

    Entered around each timed call (not once per case), so that the libraries a reference loads on
    its first call (PyBaMM's OpenMP and OpenBLAS) are limited from its next call on.  Without
    threadpoolctl it does nothing; the header then says the pools are not pinned.

    Parameters
    ----------
    threads : int
        The limit (the runner's ``--threads``).
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        yield
        return
    with threadpool_limits(threads):
        yield
