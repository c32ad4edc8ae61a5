"""The one validator for array arguments of public functions.

Every public function passes its array arguments through :func:`as_array` so that
messages name the argument and C kernels receive contiguous float64 data.
"""
from __future__ import annotations

from typing import Any, Optional, Sequence

import math
import operator

import numpy as np


def as_array(
    value,
    name: str,
    *,
    ndim: Optional[int | Sequence[int]] = None,
    shape: Optional[Sequence[Optional[int]]] = None,
    finite: bool = True,
    allow_nan: bool = False,
    min_size: int = 0,
    increasing: bool = False,
    lo: Optional[float] = None,
    hi: Optional[float] = None,
) -> np.ndarray:
    """Return ``value`` as a C-contiguous float64 array, or raise naming ``name``.

    Parameters
    ----------
    value : array_like
        Numbers (bools and integers are converted; strings, objects and complex are rejected).
    name : str
        Argument name used in error messages.
    ndim : int or sequence of int, optional
        Allowed numbers of dimensions.
    shape : sequence of int or None, optional
        Required shape; ``None`` entries match any length.
    finite : bool
        Reject inf and NaN (NaN is still allowed when ``allow_nan``).
    min_size : int
        Minimum number of elements.
    increasing : bool
        For 1-D arrays, require strictly increasing values.
    lo, hi : float, optional
        Inclusive bounds on every element.

    Returns
    -------
    numpy.ndarray
        ``value`` itself when it already qualifies, else a converted copy; the input
        is never modified.
    """
    if value is None:
        raise TypeError(f"{name}: expected an array of numbers, got None")
    arr = np.asarray(value)
    if arr.dtype == object or arr.dtype.kind in "USVcmM":
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            raise ValueError(f"{name}: expected {' or '.join(map(str, allowed))} dimension(s), got shape {arr.shape}")
    if shape is not None:
        if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
            want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    if arr.size < min_size:
        raise ValueError(f"{name}: expected at least {min_size} element(s), got {arr.size}")
    if finite:
        bad = ~np.isfinite(arr)
        if allow_nan:
            bad &= ~np.isnan(arr)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ValueError(f"{name}: non-finite value {arr[idx]} at index {idx if arr.ndim != 1 else idx[0]}")
    if increasing:
        if arr.ndim != 1:
            raise ValueError(f"{name}: expected a 1-D increasing array, got shape {arr.shape}")
        d = np.diff(arr)
        if (d <= 0).any():
            k = int(np.argmax(d <= 0))
            kind = "repeated" if d[k] == 0 else "decreasing"
            raise ValueError(f"{name}: must be strictly increasing; {kind} at index {k + 1} ({arr[k]} -> {arr[k + 1]})")
    if lo is not None and arr.size and np.nanmin(arr) < lo:
        raise ValueError(f"{name}: values must be >= {lo}, got minimum {np.nanmin(arr)}")
    if hi is not None and arr.size and np.nanmax(arr) > hi:
        raise ValueError(f"{name}: values must be <= {hi}, got maximum {np.nanmax(arr)}")
    return arr


def as_positive_int(value, name: str, *, hi: Optional[int] = None) -> int:
    """Return ``value`` as a positive int (at most ``hi``), or raise naming ``name``."""
    if isinstance(value, bool) or not hasattr(value, "__index__"):
        raise TypeError(f"{name}: expected a positive integer, got {type(value).__name__}")
    try:
        v = operator.index(value)     # an array has __index__ too, but only a 0-d integer one converts
    except TypeError:
        raise TypeError(f"{name}: expected a positive integer, got {type(value).__name__}") from None
    if v < 1:
        raise ValueError(f"{name}: expected a positive integer, got {v}")
    if hi is not None and v > hi:
        raise ValueError(f"{name}: expected at most {hi}, got {v}")
    return v


def as_bool(value, name: str) -> bool:
    """Return ``value`` (a bool or a NumPy bool) as a bool, or raise naming ``name``: a flag is not
    inferred from the truth value of a number, a string or an array."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name}: expected True or False, got {type(value).__name__}")
    return bool(value)


def as_choice(value, choices: Sequence[str], name: str) -> str:
    """Return ``value`` if it is one of the strings ``choices``, or raise naming ``name``."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def as_instance(value, cls, name: str, *, optional: bool = False) -> Any:
    """Return ``value`` if it is an instance of ``cls`` (a class or a tuple of classes; None too when
    ``optional``), or raise a TypeError naming ``name``."""
    if (optional and value is None) or isinstance(value, cls):
        return value
    want = " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
    raise TypeError(f"{name}: expected {want}{' or None' if optional else ''}, got {type(value).__name__}")


def as_path(value, name: str) -> Any:
    """Return ``value`` (a str or an os.PathLike) as a :class:`pathlib.Path`, None as None, or raise
    naming ``name``."""
    import os
    from pathlib import Path

    if value is None:
        return None
    if not isinstance(value, (str, os.PathLike)):
        raise TypeError(f"{name}: expected a path (str or os.PathLike) or None, got {type(value).__name__}")
    if not os.fspath(value):
        raise ValueError(f"{name}: expected a path, got an empty string")
    return Path(value)


def as_axes(ax, name: str, n: int = 1) -> Any:
    """Return ``ax`` (None, a matplotlib Axes, or with ``n`` > 1 a sequence of ``n`` Axes), or raise
    naming ``name``."""
    from matplotlib.axes import Axes

    if ax is None:
        return None
    if n == 1:
        return as_instance(ax, Axes, name, optional=True)
    try:
        seq = list(np.asarray(ax, dtype=object).reshape(-1)) if isinstance(ax, np.ndarray) else list(ax)
    except TypeError:
        raise TypeError(f"{name}: expected a sequence of {n} matplotlib Axes, got {type(ax).__name__}") from None
    if len(seq) != n or not all(isinstance(a, Axes) for a in seq):
        raise TypeError(f"{name}: expected a sequence of {n} matplotlib Axes, got {ax!r}")
    return seq


def as_float(value, name: str, *, lo: Optional[float] = None, hi: Optional[float] = None,
             lo_open: bool = False) -> float:
    """Return ``value`` as a finite float within bounds, or raise naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
    v = float(value)
    if not math.isfinite(v):  # math, not numpy: this runs once per closed-loop step
        raise ValueError(f"{name}: expected a finite number, got {v}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{name}: expected {'>' if lo_open else '>='} {lo}, got {v}")
    if hi is not None and v > hi:
        raise ValueError(f"{name}: expected <= {hi}, got {v}")
    return v


def as_dataset(value, name: str, *, variables: Sequence[str] = (), dims: Sequence[str] = (),
               strategies: Sequence[str] = ()) -> Any:
    """Return ``value`` if it is an :class:`xarray.Dataset` with the data ``variables``, the dimensions
    ``dims`` and (when given) a ``strategy`` coordinate holding ``strategies``, or raise naming ``name``."""
    import xarray as xr

    as_instance(value, xr.Dataset, name)
    missing = [v for v in variables if v not in value.data_vars] + [d for d in dims if d not in value.dims]
    if strategies:
        have = [str(s) for s in np.atleast_1d(value["strategy"].values)] if "strategy" in value.coords else []
        missing += [f"strategy {s!r}" for s in strategies if s not in have]
    if missing:
        raise ValueError(f"{name}: the dataset has no {', '.join(map(str, missing))}")
    return value
