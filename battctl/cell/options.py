"""How a DFN is discretised and solved: :class:`Mesh` and :class:`DFNOptions`.

Everything that builds on the DFN (film maps, the ECM identification, the feasibility table, the
parallel cells of Chapter 4) nests a :class:`DFNOptions`, so a mesh, a tolerance or an integrator is
chosen in one place and is part of every cache key.  The codes the C core takes are the indices of
the name tuples it exports (``battctl._core.DFN_INTEGRATORS`` and the like).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import Any, Iterator, Mapping

from .. import _core
from .._validate import as_float, as_positive_int
from ..cache import OMIT_DEFAULT

#: Most shells per particle the C model accepts.
MAX_SHELLS = 200
#: Most finite-volume cells per region the C model accepts.
MAX_CELLS_PER_REGION = 1000


@dataclass(frozen=True)
class Mesh:
    """The finite-volume mesh of a DFN.

    Parameters
    ----------
    n_neg, n_sep, n_pos : int
        Cells across the anode, separator and cathode.
    n_r_neg, n_r_pos : int
        Spherical shells per anode / cathode particle.
    """

    n_neg: int = 10
    n_sep: int = 10
    n_pos: int = 10
    n_r_neg: int = 10
    n_r_pos: int = 10

    def __post_init__(self) -> None:
        for f in fields(self):
            v = as_positive_int(getattr(self, f.name), f.name)
            top = MAX_SHELLS if f.name.startswith("n_r") else MAX_CELLS_PER_REGION
            if v > top:
                raise ValueError(f"{f.name}: at most {top}, got {v}")
            object.__setattr__(self, f.name, v)

    @classmethod
    def uniform(cls, n: int) -> "Mesh":
        """``n`` cells per region and ``n`` shells per particle."""
        return cls(n, n, n, n, n)

    @classmethod
    def coerce(cls, mesh: Any, name: str = "mesh") -> "Mesh":
        """A :class:`Mesh` from a Mesh or a sequence (n_neg, n_sep, n_pos, n_r_neg, n_r_pos)."""
        if isinstance(mesh, cls):
            return mesh
        if isinstance(mesh, (tuple, list)) and len(mesh) == 5:
            return cls(*mesh)
        raise TypeError(f"{name}: expected a Mesh or 5 integers (n_neg, n_sep, n_pos, n_r_neg, n_r_pos), "
                        f"got {type(mesh).__name__}")

    def astuple(self) -> tuple[int, int, int, int, int]:
        """(n_neg, n_sep, n_pos, n_r_neg, n_r_pos), the order the C model takes."""
        return (self.n_neg, self.n_sep, self.n_pos, self.n_r_neg, self.n_r_pos)

    def __iter__(self) -> Iterator[int]:
        return iter(self.astuple())

    def __repr__(self) -> str:
        return "Mesh({}, {}, {}, {}, {})".format(*self.astuple())


MESH_FIELDS = tuple(f.name for f in fields(Mesh))


def _choice(value: str, name: str, allowed) -> str:
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, allowed))}, got {value!r}")
    return value


@dataclass(frozen=True)
class DFNOptions:
    """Mesh, tolerances and solver of a :class:`battctl.cell.DFN` (validated; unknown keywords raise).

    Parameters
    ----------
    mesh : Mesh
        The finite-volume mesh (default 10 cells per region, 10 shells per particle).
    rtol : float
        Relative tolerance of the integrator.
    atol : float
        Absolute tolerance relative to each component's typical size (concentrations to c_max,
        potentials to 1 V, film to 1 nm, currents to 1C).
    linear_solver : {"auto", "klu", "band"}
        "klu": SUNDIALS' KLU on the residual's sparsity pattern; "band": band LU.  "auto" is "klu"
        where this build has KLU, else "band" (``linear_solver_used`` says which).
    jacobian : {"auto", "fd", "analytic"}
        The iteration matrix on the KLU path (the band path always uses difference quotients):
        coloured difference quotients of the residual with IDA-sized increments, or the analytic
        matrix (``csrc/dfn/model/jacobian.c``, tested against finite differences of the C
        residual).  "auto" is "analytic" with the "bdf" integrator and "fd" with "ida", the faster
        pairing on each (benchmarks/README.md).
    integrator : {"bdf", "ida"}
        "bdf" (default): battctl's own variable-step, variable-order (1-3) BDF in C
        (``csrc/dfn/bdf/``): an input change costs one consistent-initialisation Newton solve, and
        its matrix, step size and history survive steps whose input does not change, which is what
        the closed loop does every second.  "ida": SUNDIALS IDA, restarted (IDAReInit +
        IDACalcIC) at every input change.  Same residual and tolerances.
    fallback : {"ida", "raise"}
        What a BDF run that fails does.  "ida" (default): the run is repeated by IDA from its start
        (states at the model's edge, such as an anode surface emptying under a constant-voltage hold
        of a near-empty cell, are where this happens), a :class:`battctl.errors.FallbackWarning` is
        issued and ``Simulator.stats()["ida_fallbacks"]`` counts it.  "raise": the failure raises
        :class:`battctl.SolverError`.
    max_steps : int
        Steps per segment (or per output interval on IDA) before a run fails; 0 is the default
        (500,000).
    surface : {"flux", "extrapolate"}
        The particle-surface concentration the kinetics see.  "flux" (default): the outer shell's
        value plus the surface flux over its outer half shell, c_N - j dr / (2 a F D), exact for a
        linear profile in the outer half shell.  "extrapolate": PyBaMM's finite-volume default,
        the linear extrapolation c_N + (c_N - c_{N-1}) / 2 from the two outer shells' centres (at
        rest it is the bulk value, and it lags a current step by a term first order in dr); for
        comparisons with PyBaMM at equal discretisation (``docs/cell.md``).  Needs two shells.
    """

    mesh: Mesh = field(default_factory=Mesh)
    rtol: float = 1e-6
    atol: float = 1e-6
    linear_solver: str = "auto"
    jacobian: str = "auto"
    integrator: str = "bdf"
    fallback: str = "ida"
    max_steps: int = 0
    surface: str = field(default="flux", metadata=OMIT_DEFAULT)   # added later: keys at "flux" unchanged

    def __post_init__(self) -> None:
        object.__setattr__(self, "mesh", Mesh.coerce(self.mesh))
        _choice(self.surface, "surface", _core.DFN_SURFACES)
        if self.surface == "extrapolate" and min(self.mesh.n_r_neg, self.mesh.n_r_pos) < 2:
            raise ValueError(f"surface: 'extrapolate' needs at least 2 shells per particle, got "
                             f"n_r_neg={self.mesh.n_r_neg}, n_r_pos={self.mesh.n_r_pos}")
        _choice(self.integrator, "integrator", _core.DFN_INTEGRATORS)
        _choice(self.fallback, "fallback", _core.DFN_FALLBACKS)
        _choice(self.jacobian, "jacobian", ("auto",) + _core.DFN_JACOBIANS)
        _choice(self.linear_solver, "linear_solver", ("auto",) + _core.DFN_LINEAR_SOLVERS)
        if self.linear_solver == "klu" and not _core.have_klu():
            raise ValueError("linear_solver: this build of battctl has no KLU")
        if self.linear_solver == "band" and self.jacobian == "analytic":
            raise ValueError("jacobian: the band solver uses difference quotients ('fd' or 'auto')")
        as_float(self.rtol, "rtol", lo=0.0, lo_open=True, hi=0.1)
        as_float(self.atol, "atol", lo=0.0, lo_open=True, hi=0.1)
        if isinstance(self.max_steps, bool) or not isinstance(self.max_steps, int) or not \
                0 <= self.max_steps <= 1_000_000_000:
            raise ValueError(f"max_steps: expected an int in [0, 1e9] (0: the default), got {self.max_steps!r}")

    @classmethod
    def from_kwargs(cls, **kwargs) -> "DFNOptions":
        """Options from keywords, with the mesh's fields (``n_neg=20``, ...) accepted as shortcuts.

        Unknown names raise ``TypeError`` naming the known ones.
        """
        known = {f.name for f in fields(cls)}
        bad = sorted(set(kwargs) - known - set(MESH_FIELDS))
        if bad:
            raise TypeError(f"unknown option(s): {', '.join(bad)}; known: {', '.join(sorted(known | set(MESH_FIELDS)))}")
        mesh_kw = {k: kwargs.pop(k) for k in MESH_FIELDS if k in kwargs}
        if mesh_kw:
            if "mesh" in kwargs:
                raise TypeError("give either mesh or its fields (n_neg, ...), not both")
            kwargs["mesh"] = Mesh(**mesh_kw)
        return cls(**kwargs)

    def with_(self, **changes) -> "DFNOptions":
        """A copy with ``changes`` (mesh fields accepted as in :meth:`from_kwargs`)."""
        kw: dict = {f.name: getattr(self, f.name) for f in fields(self)}
        mesh_kw = {k: changes.pop(k) for k in MESH_FIELDS if k in changes}
        kw.update(changes)
        if mesh_kw:
            kw["mesh"] = replace(Mesh.coerce(kw["mesh"]), **mesh_kw)
        return type(self).from_kwargs(**kw)

    @property
    def linear_solver_used(self) -> str:
        """The linear solver "auto" resolves to in this build."""
        if self.linear_solver != "auto":
            return self.linear_solver
        return "klu" if _core.have_klu() else "band"

    @property
    def jacobian_used(self) -> str:
        """The iteration matrix "auto" resolves to: "analytic" with "bdf" on KLU, "fd" otherwise."""
        if self.linear_solver_used == "band":
            return "fd"
        if self.jacobian != "auto":
            return self.jacobian
        return "analytic" if self.integrator == "bdf" else "fd"

    def codes(self) -> Mapping[str, int]:
        """The C core's codes of these options (indices of the exported name tuples)."""
        return {"linear_solver": _core.DFN_LINEAR_SOLVERS.index(self.linear_solver_used),
                "jacobian": _core.DFN_JACOBIANS.index(self.jacobian_used),
                "integrator": _core.DFN_INTEGRATORS.index(self.integrator),
                "fallback": _core.DFN_FALLBACKS.index(self.fallback),
                "surface": _core.DFN_SURFACES.index(self.surface)}


__all__ = ["Mesh", "DFNOptions", "MESH_FIELDS"]
