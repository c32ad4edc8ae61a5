"""Build script for the battctl C extension ``battctl._core``.

SUNDIALS is located in this order: ``$SUNDIALS_DIR``, ``$CONDA_PREFIX``, then the
usual system prefixes. Its version is read from ``sundials_config.h``; 6.x and 7.x
are supported (the API differences live in ``csrc/core/sundials.h``).  Set
``BATTCTL_SANITIZE=1`` to build with AddressSanitizer and UBSan (development only).
"""
from __future__ import annotations

import glob
import os
import re
import subprocess
import sys
import sysconfig

from setuptools import Extension, setup

HERE = os.path.dirname(os.path.abspath(__file__))
INSTALL_HINT = """
battctl needs SUNDIALS (IDA, serial N_Vector, dense/band/KLU solvers), version 6.x or 7.x.
Install it with one of:
    apt:   sudo apt-get install libsundials-dev
    conda: conda install -c conda-forge sundials
    brew:  brew install sundials
or point SUNDIALS_DIR at a prefix holding include/sundials/sundials_config.h.
"""

REQUIRED_LIBS = [
    "sundials_ida",
    "sundials_nvecserial",
    "sundials_sunmatrixdense",
    "sundials_sunlinsoldense",
    "sundials_sunmatrixband",
    "sundials_sunlinsolband",
    "sundials_sunmatrixsparse",
]


def _multiarch() -> str:
    try:
        out = subprocess.run(["gcc", "-print-multiarch"], capture_output=True, text=True, check=False)
        return out.stdout.strip()
    except OSError:
        return ""


def _candidate_prefixes() -> list[tuple[str, str]]:
    cands = []
    if os.environ.get("SUNDIALS_DIR"):
        cands.append(("SUNDIALS_DIR", os.environ["SUNDIALS_DIR"]))
    if os.environ.get("CONDA_PREFIX"):
        cands.append(("CONDA_PREFIX", os.environ["CONDA_PREFIX"]))
    for p in ("/usr", "/usr/local", "/opt/homebrew", "/opt/local"):
        cands.append(("system", p))
    return cands


def _libdirs(prefix: str) -> list[str]:
    dirs = [os.path.join(prefix, "lib"), os.path.join(prefix, "lib64")]
    ma = _multiarch()
    if ma:
        dirs.insert(0, os.path.join(prefix, "lib", ma))
    return [d for d in dirs if os.path.isdir(d)]


def _has_lib(libdir: str, name: str) -> bool:
    return any(glob.glob(os.path.join(libdir, f"lib{name}{ext}")) for ext in (".so", ".dylib", ".a", ".so.*"))


def _mpi_include_dirs() -> list[str]:
    """Include dirs for mpi.h (SUNDIALS 7 built with MPI includes it from sundials_types.h)."""
    for cmd in (["mpicc", "-showme:incdirs"], ["mpicc", "-show"]):
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=30).stdout
        except (OSError, subprocess.TimeoutExpired):
            continue
        dirs = [t[2:] if t.startswith("-I") else t for t in out.split()
                if t.startswith("-I") or (cmd[1] == "-showme:incdirs" and t.startswith("/"))]
        dirs = [d for d in dirs if os.path.isfile(os.path.join(d, "mpi.h"))]
        if dirs:
            return dirs
    ma = _multiarch()
    for d in (f"/usr/include/{ma}/mpi", "/usr/include/mpi", f"/usr/lib/{ma}/openmpi/include",
              "/usr/include/openmpi", "/opt/homebrew/include", "/usr/local/include"):
        if os.path.isfile(os.path.join(d, "mpi.h")):
            return [d]
    return []


def find_sundials() -> dict:
    """Return include/library settings for the first usable SUNDIALS prefix."""
    tried = []
    for origin, prefix in _candidate_prefixes():
        cfg = os.path.join(prefix, "include", "sundials", "sundials_config.h")
        if not os.path.isfile(cfg):
            tried.append(f"{prefix} ({origin}): no include/sundials/sundials_config.h")
            continue
        with open(cfg, encoding="utf-8", errors="replace") as fh:
            text = fh.read()
        m = re.search(r'#define\s+SUNDIALS_VERSION_MAJOR\s+(\d+)', text)
        major = int(m.group(1)) if m else 0
        if major not in (6, 7):
            tried.append(f"{prefix} ({origin}): SUNDIALS major version {major} is not 6 or 7")
            continue
        if "SUNDIALS_DOUBLE_PRECISION 1" not in text:
            tried.append(f"{prefix} ({origin}): SUNDIALS is not built in double precision")
            continue
        libdir = next((d for d in _libdirs(prefix) if _has_lib(d, "sundials_ida")), None)
        if libdir is None:
            tried.append(f"{prefix} ({origin}): headers found but no libsundials_ida")
            continue
        libs = list(REQUIRED_LIBS)
        missing = [lib for lib in libs if not _has_lib(libdir, lib)]
        if missing:
            tried.append(f"{prefix} ({origin}): missing libraries {', '.join(missing)}")
            continue
        if major >= 7:
            libs.append("sundials_core")
        macros = [("BC_SUNDIALS_MAJOR", str(major))]
        incdirs = [os.path.join(prefix, "include")]
        if re.search(r"#define\s+SUNDIALS_MPI_ENABLED\s+1", text):
            mpi = _mpi_include_dirs() + ([os.path.join(os.environ["CONDA_PREFIX"], "include")]
                                         if os.environ.get("CONDA_PREFIX") else [])
            mpi = [d for d in mpi if os.path.isfile(os.path.join(d, "mpi.h"))]
            if not mpi:
                tried.append(f"{prefix} ({origin}): SUNDIALS was built with MPI but mpi.h was not found "
                             "(install an MPI development package, e.g. apt-get install mpi-default-dev)")
                continue
            incdirs += mpi[:1]
        if "SUNDIALS_SUNLINSOL_KLU 1" in text and _has_lib(libdir, "sundials_sunlinsolklu"):
            for sub in ("suitesparse", ""):
                d = os.path.join(prefix, "include", sub)
                if os.path.isfile(os.path.join(d, "klu.h")):
                    incdirs.append(d)
                    libs.append("sundials_sunlinsolklu")
                    macros.append(("BC_HAVE_KLU", "1"))
                    break
        return {
            "prefix": prefix,
            "origin": origin,
            "major": major,
            "include_dirs": incdirs,
            "library_dirs": [libdir],
            "libraries": libs,
            "define_macros": macros,
            "runtime_library_dirs": [] if prefix in ("/usr",) or sys.platform == "win32" else [libdir],
        }
    sys.stderr.write("\n".join(["", "SUNDIALS was not found. Looked in:"] + ["  " + t for t in tried]) + INSTALL_HINT)
    raise SystemExit(1)


def numpy_include() -> str:
    import numpy

    return numpy.get_include()


def extension() -> Extension:
    sun = find_sundials()
    print(f"battctl: using SUNDIALS {sun['major']}.x from {sun['prefix']} ({sun['origin']})")
    sources = sorted(
        os.path.relpath(p, HERE) for p in glob.glob(os.path.join(HERE, "csrc", "**", "*.c"), recursive=True)
    )
    cflags = ["-std=c11", "-O3", "-Wall", "-Wextra", "-pthread", "-fno-strict-aliasing"]
    ldflags = ["-pthread"]
    if os.environ.get("BATTCTL_SANITIZE"):
        # float-cast-overflow is not part of "undefined": a NaN or 1e300 cast to int is caught only with it
        san = "-fsanitize=address,undefined,float-cast-overflow"
        cflags += ["-O1", "-g", san, "-fno-sanitize-recover=undefined,float-cast-overflow", "-fno-omit-frame-pointer"]
        ldflags += [san]
    if sysconfig.get_platform().startswith("win"):
        cflags, ldflags = [], []
    return Extension(
        "battctl._core",
        sources=sources,
        include_dirs=[os.path.join(HERE, "csrc"), numpy_include()] + sun["include_dirs"],
        library_dirs=sun["library_dirs"],
        libraries=sun["libraries"] + ["m"],
        runtime_library_dirs=sun["runtime_library_dirs"],
        define_macros=sun["define_macros"] + [("NPY_NO_DEPRECATED_API", "NPY_1_20_API_VERSION")],
        extra_compile_args=cflags,
        extra_link_args=ldflags,
        depends=sorted(glob.glob(os.path.join(HERE, "csrc", "**", "*.h"), recursive=True)),
    )


if __name__ == "__main__":  # setuptools' build backend runs this file as __main__
    setup(ext_modules=[extension()])
