"""The one validator for array arguments of public functions.

Every public function passes its array arguments through :func:`as_array` so that
messages name the argument and C kernels receive contiguous float64 data.
"""
from __future__ import annotations

from typing import Optional, Sequence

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


def as_positive_int(value, name: str) -> int:
    """Return ``value`` as a positive int, or raise naming ``name``."""
    if isinstance(value, bool) or not hasattr(value, "__index__"):
        raise TypeError(f"{name}: expected a positive integer, got {type(value).__name__}")
    try:
        v = operator.index(value)     # an array has __index__ too, but only a 0-d integer one converts
    except TypeError:
        raise TypeError(f"{name}: expected a positive integer, got {type(value).__name__}") from None
    if v < 1:
        raise ValueError(f"{name}: expected a positive integer, got {v}")
    return v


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
