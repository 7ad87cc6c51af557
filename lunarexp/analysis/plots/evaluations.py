"""Cross-evaluation figures: the transfer matrix as heat maps, metrics against zeta.

Conventions as in :mod:`lunarexp.analysis.plots`: Agg canvas, no pyplot, a Figure returned
(a PNG written too given ``png_path``). zeta is in N/m^3 on a log axis.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from lunarexp.analysis.plots.style import _figure, _finish


def plot_transfer_matrix(
    cells: pd.DataFrame,
    labels: Mapping[str, str],
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """One heat map per metric of ``labels``: rows = trained on, columns = evaluated on,
    each cell annotated with its mean; ``cells`` has columns trained_on, evaluated_on,
    metric and mean (one scenario). Colour is per panel (its own range; a fraction metric
    such as ``fell`` spans 0-1, so a panel of zeros reads as none rather than mid-range)."""
    trained = list(dict.fromkeys(cells["trained_on"]))
    evaluated = list(dict.fromkeys(cells["evaluated_on"]))
    fig = _figure((3.2 * len(labels) + 0.8, 0.6 * len(trained) + 1.8))
    axes = np.atleast_1d(fig.subplots(1, len(labels), squeeze=False)[0])
    for ax, (metric, label) in zip(axes, labels.items(), strict=True):
        grid = np.full((len(trained), len(evaluated)), np.nan)
        for c in cells[cells["metric"] == metric].itertuples(index=False):
            grid[trained.index(c.trained_on), evaluated.index(c.evaluated_on)] = c.mean
        limits = (0.0, 1.0) if metric == "fell" else (None, None)
        image = ax.imshow(
            np.ma.masked_invalid(grid),
            cmap="viridis",
            aspect="auto",
            vmin=limits[0],
            vmax=limits[1],
        )
        for (i, j), value in np.ndenumerate(grid):
            if np.isfinite(value):
                text = f"{value:.0f}" if abs(value) >= 100 else f"{value:.3g}"
                ax.text(j, i, text, ha="center", va="center", color="w", fontsize=8)
        ax.set_xticks(range(len(evaluated)), evaluated, rotation=30, ha="right")
        ax.set_yticks(range(len(trained)), trained)
        ax.set_xlabel("evaluated on")
        ax.set_title(label, fontsize=9)
        fig.colorbar(image, ax=ax, shrink=0.8)
    axes[0].set_ylabel("trained on")
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)


def plot_zeta_sensitivity(
    points: pd.DataFrame,
    labels: Mapping[str, str],
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """One panel per metric of ``labels`` against ``eval_zeta`` (log x), one line per
    ``policy``; zetas with a ``preset`` name are marked by dotted vertical lines named at
    the top. ``points`` is one scenario of :func:`lunarexp.report.tables.zeta.zeta_points`."""
    fig = _figure((3.4 * len(labels), 3.6))
    axes = fig.subplots(1, len(labels), squeeze=False)[0]
    presets = (
        points[points["preset"] != ""]
        .groupby("eval_zeta")["preset"]
        .agg(lambda p: ", ".join(sorted(set(", ".join(p).split(", ")))))
    )
    for ax, (metric, label) in zip(axes, labels.items(), strict=True):
        for policy, line in points.groupby("policy", sort=True):
            line = line.sort_values("eval_zeta")
            ax.plot(line["eval_zeta"], line[metric], marker="o", label=policy)
        for zeta, name in presets.items():
            ax.axvline(zeta, color="0.5", linestyle=":", linewidth=1)
            ax.text(
                zeta,
                1.0,
                f" {name}",
                transform=ax.get_xaxis_transform(),
                rotation=90,
                va="top",
                ha="left",
                fontsize=7,
                color="0.3",
            )
        ax.set_xscale("log")
        ax.set_xlabel("evaluation zeta, N/m^3")
        ax.set_title(label, fontsize=9)
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)
