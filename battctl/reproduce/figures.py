"""The report's figures, numbered as in the thesis, drawn from the nodes' artefacts and saved as PNG."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np


def _fig_2_6(a: dict, fig) -> None:
    ax = fig.add_subplot(111)
    a["film_map"].plot(ax=ax)
    ax.set_title("Film growth rate map of the DFN (cf. thesis Fig. 2.6)")


def _fig_2_16(a: dict, fig) -> None:
    c = a["chain"]
    ax = fig.add_subplot(111)
    mi = 1609.344
    ax.plot(c["grid_m"] / mi, c["cdf_ref"], "k-", label="NHTS 2009 reference (lognormal)")
    ax.plot(c["grid_m"] / mi, c["cdf_chain"], "C0--", label="Markov chain")
    d = np.sort(c["library_distance_m"]) / mi
    ax.step(d, np.arange(1, d.size + 1) / d.size, "C1:", where="post", label=f"{d.size} sampled cycles")
    ax.set_xlim(0, 150)
    ax.set_xlabel("daily distance [mi]")
    ax.set_ylabel("cumulative share")
    ax.set_title(f"Trip lengths (cf. thesis Fig. 2.16), KS distance {c['ks_distance']:.3f}")
    ax.legend(fontsize=8)


def _fig_3_4(a: dict, fig) -> None:
    s = a["strategies"]["soc"]
    ax = fig.add_subplot(111)
    for k, soc in s.items():
        ax.plot(np.arange(soc.size) / 60.0, soc, label="blended" if k == "blended" else "CDCS")
    ax.set_xlabel("time [min]")
    ax.set_ylabel("SOC")
    ax.set_title("SOC on 2 x FTP-72 (cf. thesis Fig. 3.4)")
    ax.legend()


def _fig_3_7(a: dict, fig) -> None:
    b = a["beta_sweep"]
    ax = fig.add_subplot(111)
    for beta, soc in zip(b["beta"], b["soc"]):
        ax.plot(np.arange(soc.size) / 60.0, soc, label=rf"$\beta$ = {beta:g}")
    ax.plot(np.arange(b["cdcs_soc"].size) / 60.0, b["cdcs_soc"], "k--", label="CDCS")
    ax.set_xlabel("time [min]")
    ax.set_ylabel("SOC")
    ax.set_title(r"SOC for varying $\beta$ (cf. thesis Fig. 3.7)")
    ax.legend(fontsize=8)


def _fig_3_8(a: dict, fig):
    from ..phev.study_plots import plot_size_boxes

    return plot_size_boxes(a["battery_size"]["dataset"])


def _fig_3_10(a: dict, fig):
    from ..phev.study_plots import plot_saving_vs_capacity

    return plot_saving_vs_capacity(a["trip_distance"]["dataset"])


def _fig_3_11(a: dict, fig):
    from ..phev.study_plots import plot_saving_vs_beta

    return plot_saving_vs_beta(a["price"]["dataset"], kind="per_trip")


def _pareto(h: str) -> Callable:
    def draw(a: dict, fig) -> None:
        a[f"pareto_{h}"]["set"].plot(ax=fig.add_subplot(111))
    return draw


def _fig_4_5(a: dict, fig) -> None:
    for j, (node, label) in enumerate((("table_4_1", r"$k_n \times 1$"), ("table_4_1_fast", r"$k_n \times 10$"))):
        ax = fig.add_subplot(1, 2, j + 1)
        for k, (s, z) in enumerate(a[node]["soc"].items()):
            z = np.asarray(z)
            ax.plot(z[:, 0], z[:, 1], color=f"C{k}", ls=("-", "--", ":")[k % 3], label=s)
        ax.plot([0, 1], [0, 1], color="0.7", lw=0.5)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        ax.set_aspect("equal")
        ax.set_xlabel("SOC cell 1")
        ax.set_ylabel("SOC cell 2")
        ax.set_title(f"1C charge, control model, {label}", fontsize=9)
        ax.legend(fontsize=8)


#: (number, caption, drawing function), in the thesis's order
FIGURES = (
    ("2.6", "Film growth rate over SOC and current, built from the DFN", _fig_2_6),
    ("2.16", "Daily trip lengths: the Markov chain against the NHTS 2009 reference", _fig_2_16),
    ("3.4", "SOC of the blended and CDCS policies on 2 x FTP-72", _fig_3_4),
    ("3.7", "SOC of the blended policies over beta, and CDCS", _fig_3_7),
    ("3.8", "Operating cost and energy per 100 km by pack size and strategy (box plots)", _fig_3_8),
    ("3.10", "Blending's saving over CDCS by pack size and daily trip distance", _fig_3_10),
    ("3.11", "Blending's saving over CDCS by energy price ratio beta (mean over trips)", _fig_3_11),
    ("3.14", "Film growth vs energy economy Pareto set (DFN plant)", _pareto("film")),
    ("3.18", "Ah processed vs energy economy Pareto set (DFN plant)", _pareto("ah")),
    ("4.5", "Cell SOC trajectories of the standard, DDP and heuristic charges, on Table 2.1's k_n and on "
     "k_n x 10", _fig_4_5),
)

#: number -> the nodes whose artefacts the figure is drawn from (the drawing function sees only these)
NODES = {"2.6": ("film_map",), "2.16": ("chain",), "3.4": ("strategies",), "3.7": ("beta_sweep",),
         "3.8": ("battery_size",), "3.10": ("trip_distance",), "3.11": ("price",), "3.14": ("pareto_film",),
         "3.18": ("pareto_ah",), "4.5": ("table_4_1", "table_4_1_fast")}


def figure_file(number: str) -> str:
    """The file name of figure ``number`` in the report (``"3.14"`` -> ``"fig_3_14.png"``)."""
    return f"fig_{number.replace('.', '_')}.png"


def write_figures(artefacts: dict, folder: Path) -> list[tuple]:
    """Draw every figure of :data:`FIGURES` into ``folder`` as :func:`figure_file`, each from the artefacts of
    its :data:`NODES` only.

    Returns
    -------
    list of (number, caption, path)
    """
    import sys

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")         # no display needed; a session that chose a backend keeps it
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for num, caption, draw in FIGURES:
        fig = plt.figure(figsize=(7.0, 4.4))     # pyplot's current figure: FilmMap.plot's colorbar lands on it
        try:
            own = draw({n: artefacts[n] for n in NODES[num]}, fig)   # a study's plot may return its own Figure
            if own is not None and own is not fig:
                plt.close(fig)
                fig = own
            fig.tight_layout()
            path = folder / figure_file(num)
            fig.savefig(path, dpi=90)
        finally:
            plt.close(fig)
        out.append((num, caption, path))
    return out
