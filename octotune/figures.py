"""Figures 5-8 of the paper, drawn from the analysis tables of :mod:`octotune.analysis`.

Each ``figureN(table, path, svg=False)`` writes a PNG at ``path`` (and, with ``svg=True``, an SVG
beside it with the same stem), atomically, and returns the written paths.  Figures are built on a
bare :class:`matplotlib.figure.Figure` with the Agg canvas, never pyplot, so no global backend or
figure state is touched.  Output bytes depend only on the input tables: fonts are matplotlib's
bundled DejaVu, the SVG hash salt is fixed and the date/software metadata are left out.
"""

from __future__ import annotations

import functools
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from . import OCTOMAP_PARAMETERS, POINT_CLOUD_PARAMETERS
from .analysis import METRICS, OK, OPTIMISED_PARAMETERS, _check_table
from .fileio import atomic_path

#: Dots per inch of the PNGs: readable in a report, small on disk.
DPI = 110
#: Settings that make the written bytes reproducible and independent of the user's matplotlibrc.
_RC = {"svg.hashsalt": "octotune", "svg.fonttype": "path", "font.family": "DejaVu Sans", "font.size": 9,
       "axes.titlesize": 10, "path.simplify": True}
#: Environments that get the paper's panel letters first (Figure 6a building, 6b parking).
PAPER_ENVIRONMENTS = ("building", "parking")
_PARAMETER_LABEL = {"p_max": r"$p_{max}$", "p_hit": r"$p_{h}$", "p_miss": r"$p_{m}$", "p_min": r"$p_{min}$",
                    "p_t": r"$p_{t}$"}


def _reproducible(draw):
    """Run a figure function under matplotlib's default settings plus ``_RC``, whatever the
    user's matplotlibrc says; the previous settings are restored afterwards."""
    @functools.wraps(draw)
    def wrapper(*args, **kwargs):
        with matplotlib.rc_context():
            matplotlib.rcdefaults()
            matplotlib.rcParams.update(_RC)
            return draw(*args, **kwargs)
    return wrapper


def _new_figure(width, height):
    figure = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _save(figure, path, svg):
    """Write ``figure`` as PNG at ``path`` (and SVG beside it); return the written paths."""
    path = Path(path)
    written = []
    targets = [(path, "png")] + ([(path.with_suffix(".svg"), "svg")] if svg else [])
    for target, fmt in targets:
        metadata = {"Software": None} if fmt == "png" else {"Date": None, "Creator": None}
        with atomic_path(target) as tmp:
            figure.savefig(tmp, format=fmt, dpi=DPI, metadata=metadata)
        written.append(target)
    return written


def _rank_colours(ranks):
    """A fixed colour per cloud set rank (ascending), shared by Figures 6 and 8."""
    palette = matplotlib.colormaps["tab10"].colors
    return {int(r): palette[i % len(palette)] for i, r in enumerate(sorted({int(r) for r in ranks}))}


def _panel_letter(i):
    return "abcdefghijklmnopqrstuvwxyz"[i] if i < 26 else str(i + 1)


@_reproducible
def figure5(weights, path, svg=False):
    """Figure 5: normalised NCA weight of each parameter over the data sets; a TPR, b FDR.

    ``weights`` is the NCA weights table (``metric``, ``parameter``, ``normalised_weight``); point
    cloud parameters come first, then OctoMap's, each as a box plot with the data sets as points
    (spread sideways by a fixed offset pattern, not at random).
    """
    _check_table(weights, ("metric", "parameter", "normalised_weight"), "NCA weights table")
    order = [p for p in (*POINT_CLOUD_PARAMETERS, *OCTOMAP_PARAMETERS) if p in set(weights["parameter"])]
    figure = _new_figure(max(6.0, 0.55 * len(order) + 1.5), 6.0)
    axes = figure.subplots(2, 1, sharex=True)
    colours = {p: ("tab:blue" if p in POINT_CLOUD_PARAMETERS else "tab:orange") for p in order}
    for i, (ax, metric) in enumerate(zip(axes, METRICS)):
        of_metric = weights[weights["metric"] == metric]
        data = [np.sort(of_metric.loc[of_metric["parameter"] == p, "normalised_weight"].dropna().to_numpy(float))
                for p in order]
        positions = np.arange(1, len(order) + 1)
        drawn = [(pos, d) for pos, d in zip(positions, data) if len(d)]
        if drawn:
            box = ax.boxplot([d for _, d in drawn], positions=[pos for pos, _ in drawn], widths=0.6,
                             showfliers=False, patch_artist=True)
            for patch, (pos, _) in zip(box["boxes"], drawn):
                patch.set_facecolor(colours[order[pos - 1]])
                patch.set_alpha(0.35)
        for pos, d in drawn:
            offsets = (np.arange(len(d)) % 5 - 2) * 0.06
            ax.plot(pos + offsets, d, "o", ms=3, color=colours[order[pos - 1]], mec="black", mew=0.3)
        n_point_cloud = sum(p in POINT_CLOUD_PARAMETERS for p in order)
        if 0 < n_point_cloud < len(order):
            ax.axvline(n_point_cloud + 0.5, color="grey", lw=0.8, ls="--")
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel("normalised weight")
        ax.set_title(f"({_panel_letter(i)}) {metric}", loc="left")
        ax.grid(axis="y", lw=0.3)
        if not drawn:
            ax.text(0.5, 0.5, "no weights", transform=ax.transAxes, ha="center", va="center")
    axes[-1].set_xticks(np.arange(1, len(order) + 1), [_PARAMETER_LABEL.get(p, p) for p in order],
                        rotation=35, ha="right")
    return _save(figure, path, svg)


def _environment_order(environments):
    present = sorted(set(environments))
    return [e for e in PAPER_ENVIRONMENTS if e in present] + [e for e in present if e not in PAPER_ENVIRONMENTS]


@_reproducible
def figure6(best, path, svg=False):
    """Figure 6: improvement (%) of the best setting over the default AUC on the training data sets.

    One panel per environment (a building, b parking, then any other label), one bar group per data
    set with a bar per cloud set rank, and the default setting's AUC as black diamonds on the right
    axis.  Groups whose status is not "ok" are marked with a grey cross at 0.
    """
    _check_table(best, ("dataset", "environment", "rank", "improvement_percent", "auc_default", "status"),
                 "best settings table")
    environments = _environment_order(best["environment"]) or ["(none)"]
    colours = _rank_colours(best["rank"])
    ranks = sorted(colours)
    figure = _new_figure(7.0, 2.8 * len(environments))
    axes = figure.subplots(len(environments), 1, squeeze=False, sharey=True)[:, 0]
    width = 0.8 / max(len(ranks), 1)
    for i, (ax, environment) in enumerate(zip(axes, environments)):
        panel = best[best["environment"] == environment]
        datasets = sorted(set(panel["dataset"]))
        twin = ax.twinx()
        for j, rank in enumerate(ranks):
            rows = panel[panel["rank"] == rank].set_index("dataset").reindex(datasets)
            x = np.arange(len(datasets)) - 0.4 + width * (j + 0.5)
            ok = (rows["status"] == OK).to_numpy()
            ax.bar(x[ok], rows["improvement_percent"].to_numpy(float)[ok], width, color=colours[rank],
                   label=f"rank {rank}")
            excluded = ~ok & rows["status"].notna().to_numpy()
            if excluded.any():
                ax.plot(x[excluded], np.zeros(excluded.sum()), "x", color="grey")
            twin.plot(x[ok], rows["auc_default"].to_numpy(float)[ok], "D", ms=3, color="black")
        ax.axhline(0.0, color="black", lw=0.6)
        ax.set_xticks(np.arange(len(datasets)), datasets, rotation=30, ha="right")
        ax.set_ylabel("improvement over default (%)")
        twin.set_ylabel("default AUC (\u25c6)")
        twin.set_ylim(0.0, 1.0)
        ax.set_title(f"({_panel_letter(i)}) {environment}", loc="left")
        ax.grid(axis="y", lw=0.3)
    if ranks:
        handles, labels = axes[0].get_legend_handles_labels()
        figure.legend(handles, labels, loc="outside upper center", ncols=min(len(ranks), 6), fontsize=7)
    return _save(figure, path, svg)


@_reproducible
def figure7(frequency, path, svg=False):
    """Figure 7: frequency of each optimal value of p_max, p_hit, p_miss and p_min per rank group.

    ``frequency`` is :func:`octotune.analysis.optimum_frequency`'s table; each of the four panels has a
    bar group per cloud set rank and a bar per value (colour = value, legend per panel).
    """
    _check_table(frequency, ("parameter", "rank", "value", "count"), "optimum frequency table")
    figure = _new_figure(8.0, 5.5)
    axes = figure.subplots(2, 2).ravel()
    for i, (ax, parameter) in enumerate(zip(axes, OPTIMISED_PARAMETERS)):
        rows = frequency[frequency["parameter"] == parameter]
        ranks = sorted({int(r) for r in rows["rank"]})
        values = sorted({float(v) for v in rows["value"]})
        cmap = matplotlib.colormaps["viridis"]
        width = 0.8 / max(len(values), 1)
        for j, value in enumerate(values):
            counts = rows[rows["value"] == value].set_index("rank")["count"].reindex(ranks, fill_value=0)
            x = np.arange(len(ranks)) - 0.4 + width * (j + 0.5)
            colour = cmap(j / max(len(values) - 1, 1))
            ax.bar(x, counts.to_numpy(float), width, color=colour, label=f"{value:g}")
        ax.set_xticks(np.arange(len(ranks)), [str(r) for r in ranks])
        ax.set_xlabel("cloud set rank")
        ax.set_ylabel("frequency")
        ax.set_title(f"({_panel_letter(i)}) {_PARAMETER_LABEL[parameter]}", loc="left")
        ax.grid(axis="y", lw=0.3)
        if values:
            ax.legend(fontsize=7, title="optimal\nvalue", title_fontsize=7, loc="center left",
                      bbox_to_anchor=(1.0, 0.5))
        else:
            ax.text(0.5, 0.5, "no valid optimum", transform=ax.transAxes, ha="center", va="center")
    return _save(figure, path, svg)


@_reproducible
def figure8(validation, path, svg=False):
    """Figure 8: validation on the test data sets, improvement (%) against the default AUC.

    ``validation`` is :func:`octotune.analysis.validation_improvement`'s table; one point per (test
    data set, rank) with status "ok", colour = rank, marker = environment.
    """
    _check_table(validation, ("dataset", "environment", "rank", "auc_default", "improvement_percent", "status"),
                 "validation improvement table")
    figure = _new_figure(7.0, 4.0)
    ax = figure.subplots()
    ok = validation[validation["status"] == OK]
    colours = _rank_colours(validation["rank"])
    markers = dict(zip(_environment_order(validation["environment"]), "os^vDP*X"))
    for environment, marker in markers.items():
        for rank, colour in colours.items():
            rows = ok[(ok["environment"] == environment) & (ok["rank"] == rank)]
            if len(rows):
                ax.plot(rows["auc_default"].to_numpy(float), rows["improvement_percent"].to_numpy(float),
                        marker, color=colour, mec="black", mew=0.4, ls="none", label=f"{environment}, rank {rank}")
    ax.axhline(0.0, color="black", lw=0.6)
    ax.set_xlabel("default AUC")
    ax.set_ylabel("improvement of the optimised setting (%)")
    n_excluded = int((validation["status"] != OK).sum())
    title = "validation on test data sets" + (f" ({n_excluded} excluded: NaN AUC)" if n_excluded else "")
    ax.set_title(title, loc="left")
    ax.grid(lw=0.3)
    if len(ok):
        ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.0, 0.5))
    else:
        ax.text(0.5, 0.5, "no valid validation result", transform=ax.transAxes, ha="center", va="center")
    return _save(figure, path, svg)
