"""Why the optimal switching pattern is what it is: the film map's curvature in current and in SOC.

Charging two cells in parallel, a controller chooses each step between splitting the pack current
I between them and sending all of it into one cell while the other rests.  At equal SOC z the film
grown per unit time is

    split:      2 r(z, I/2)          sequence:   r(z, I) + r(z, 0),

so the sign of the map's second difference in current,

    C_I(z, I) = r(z, I) + r(z, 0) - 2 r(z, I/2),                                   (1)

decides the immediate choice: C_I > 0 (convex in current) makes splitting, i.e. equal charging,
grow less film; C_I < 0 (concave) makes sequencing grow less.  The thesis states the current
dependence (Sec. 2.1.3: "the film growth rate also increases ... for increasing charge current",
Fig. 2.6) but argues the switching pattern from the rest curve's curvature in SOC alone (Sec. 4.3.3,
Fig. 4.3: drive SOCs apart where r(z, 0) is concave, equalise where convex).  Both act: once the
cells are apart, the SOC term C_z(z, dz) = r(z + dz, 0) + r(z - dz, 0) - 2 r(z, 0) < 0 (concave)
rewards keeping them apart, while C_I > 0 penalises every step that charges one cell instead of two.
On battctl's map (Table 2.1 kinetics) C_I > 0 at every SOC and it wins: the DDP never separates the
cells.  Symmetric Butler-Volmer kinetics give a film rate that grows roughly like x + sqrt(1 + x^2)
with x proportional to I / k_n (the anode's exchange current), so a slow anode rate constant k_n makes
the map strongly convex in current; :mod:`battctl.switching.sensitivity` scales k_n and shows the
thesis's pattern appear.
"""
from __future__ import annotations

import numpy as np

from .._validate import as_array, as_axes, as_float, as_instance
from ..aging.film_map import FilmMap


def current_curvature(fmap: FilmMap, soc, current_A) -> np.ndarray:
    """C_I(z, I) of eq. (1) [m/s] on the grid ``soc`` x ``current_A``.

    Parameters
    ----------
    fmap : FilmMap
    soc : array_like, shape (m,)
        SOCs [-].
    current_A : array_like, shape (n,)
        Pack currents I [A] (< 0 charge); I, I/2 and 0 must lie inside the map.

    Returns
    -------
    (m, n) array: > 0 where splitting I between two cells at equal SOC grows less film than
    sending it into one, < 0 where sequencing does.
    """
    if not isinstance(fmap, FilmMap):
        raise TypeError(f"fmap: expected a FilmMap, got {type(fmap).__name__}")
    z = as_array(soc, "soc", ndim=1, min_size=1, lo=0.0, hi=1.0)
    i = as_array(current_A, "current_A", ndim=1, min_size=1)
    if i.min() < fmap.current_A[0] or i.max() > fmap.current_A[-1]:
        raise ValueError(f"current_A: [{i.min():.3g}, {i.max():.3g}] A leaves the map's range "
                         f"[{fmap.current_A[0]:.3g}, {fmap.current_A[-1]:.3g}] A")
    Z, I = np.meshgrid(z, i, indexing="ij")
    return fmap.rate(Z, I) + fmap.rate(Z, np.zeros_like(I)) - 2.0 * fmap.rate(Z, 0.5 * I)


def relative_current_curvature(fmap: FilmMap, soc, current_A) -> np.ndarray:
    """C_I / (r(z, I) + r(z, 0)): the share of the sequenced film that splitting saves (< 0: costs) [-]."""
    z = as_array(soc, "soc", ndim=1, min_size=1, lo=0.0, hi=1.0)
    i = as_array(current_A, "current_A", ndim=1, min_size=1)
    Z, I = np.meshgrid(z, i, indexing="ij")
    return current_curvature(fmap, z, i) / (fmap.rate(Z, I) + fmap.rate(Z, np.zeros_like(I)))


def soc_curvature(fmap: FilmMap, soc, dz: float = 0.1) -> np.ndarray:
    """C_z(z, dz) = r(z + dz, 0) + r(z - dz, 0) - 2 r(z, 0) [m/s] (thesis Fig. 4.3's argument):
    < 0 where two cells dz above and below z grow less film at rest than two at z.  NaN where
    z +- dz leaves [0, 1]."""
    if not isinstance(fmap, FilmMap):
        raise TypeError(f"fmap: expected a FilmMap, got {type(fmap).__name__}")
    z = as_array(soc, "soc", ndim=1, min_size=1, lo=0.0, hi=1.0)
    dz = as_float(dz, "dz", lo=0.0, lo_open=True, hi=0.5)
    r = lambda x: fmap.rate(np.clip(x, 0.0, 1.0), np.zeros_like(x))  # noqa: E731
    out = r(z + dz) + r(z - dz) - 2.0 * r(z)
    return np.where((z - dz >= 0.0) & (z + dz <= 1.0), out, np.nan)


def plot_curvature(fmap: FilmMap, pack_current_A: float = -2.3, *, soc=None, axes=None, title: str = ""):
    """Two panels: the relative curvature in current over SOC x charge current (eq. 1), and the
    rest curve's curvature in SOC (Fig. 4.3's argument), each with its sign marked.

    Parameters
    ----------
    fmap : FilmMap
    pack_current_A : float
        The pack current of interest [A] (< 0 charge), marked on the first panel.
    soc : array_like, optional
        SOC axis (default 0.05 ... 0.95).
    axes : pair of matplotlib Axes, optional
    """
    import matplotlib.pyplot as plt

    as_instance(fmap, FilmMap, "fmap")
    as_axes(axes, "axes", 2)
    as_instance(title, str, "title")
    pack_current_A = as_float(pack_current_A, "pack_current_A")
    if pack_current_A >= 0.0:
        raise ValueError(f"pack_current_A: expected a charge current (< 0 A), got {pack_current_A}")
    z = np.linspace(0.05, 0.95, 91) if soc is None else as_array(soc, "soc", ndim=1, min_size=2)
    lo = max(fmap.current_A[0], 2.5 * pack_current_A)
    # below two current steps of the table, I/2 falls in the bilinear cell next to 0, where the
    # interpolant is linear in I and the second difference is 0 by construction: not shown
    neg = fmap.current_A[fmap.current_A < 0.0]
    d_i = float(np.min(np.diff(fmap.current_A))) if neg.size == 0 else float(-neg.max())
    i = np.linspace(lo, 0.0, 41)[:-1]
    i = i[i <= -2.0 * d_i]
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 4))
    rel = relative_current_curvature(fmap, z, i) * 100.0
    m = np.nanmax(np.abs(rel))
    cs = axes[0].contourf(-i, z, rel, levels=np.linspace(-m, m, 21), cmap="RdBu_r")
    axes[0].contour(-i, z, rel, levels=[0.0], colors="k")
    plt.colorbar(cs, ax=axes[0], label="[r(I) + r(0) - 2 r(I/2)] / [r(I) + r(0)]  [%]")
    axes[0].axvline(-pack_current_A, color="k", ls=":", label=f"pack current {-pack_current_A:.2g} A")
    axes[0].set_xlabel("charge current I [A]")
    axes[0].set_ylabel("SOC [-]")
    axes[0].set_title("curvature in current (> 0: splitting grows less)")
    axes[0].legend(loc="lower right", fontsize=8)
    cz = soc_curvature(fmap, z, 0.1) * 1e9 * 3600.0
    axes[1].plot(z, cz, "k-")
    axes[1].axhline(0.0, color="0.6", lw=0.8)
    axes[1].fill_between(z, cz, 0.0, where=cz < 0, color="C0", alpha=0.3, label="concave: separate")
    axes[1].fill_between(z, cz, 0.0, where=cz > 0, color="C3", alpha=0.3, label="convex: equalise")
    axes[1].set_xlabel("SOC z [-]")
    axes[1].set_ylabel("r(z+0.1,0) + r(z-0.1,0) - 2 r(z,0)  [nm/h]")
    axes[1].set_title("curvature of the rest curve in SOC (thesis Fig. 4.3)")
    axes[1].legend(fontsize=8)
    if title:
        axes[0].figure.suptitle(title)
    return axes


__all__ = ["current_curvature", "relative_current_curvature", "soc_curvature", "plot_curvature"]
