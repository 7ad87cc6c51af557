"""Distributions of per-traversal metrics, one group (e.g. contact model) per colour.

Conventions: ``df`` has one row per traversal; a metric column's name, with its unit
suffix, or the label given for it labels the axis; NaN values are left out and group
sizes are shown in the legends. :func:`plot_metric_overlay` colours the groups by
:func:`lunarexp.analysis.plots.style.contact_colors`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from lunarexp.analysis.plots.style import _figure, _finish, contact_colors


def plot_distributions(
    df: pd.DataFrame,
    metric: str,
    by: str = "contact",
    bins: int = 20,
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """Distribution of one per-traversal metric for each group (e.g. rigid vs soft).

    Left: overlaid histograms; right: box plots (median, quartiles, 1.5 IQR whiskers).
    NaN values are dropped; group sizes are shown in the legend.

    Args:
        df: one row per traversal, with columns ``metric`` and ``by``.
        metric: column to plot (its name, with its unit suffix, labels the axis).
        by: column whose values form the groups.
        bins: histogram bins, shared by all groups.
        title: optional figure title.
        png_path: where to save a PNG, if given.
    """
    missing = {metric, by} - set(df.columns)
    if missing:
        raise ValueError(f"df lacks columns {sorted(missing)}")
    data = df[[by, metric]].dropna()
    if data.empty:
        raise ValueError(f"no finite values of {metric!r} to plot")
    groups = [
        (str(key), grp[metric].to_numpy(dtype=float)) for key, grp in data.groupby(by, sort=True)
    ]
    edges = np.histogram_bin_edges(data[metric].to_numpy(dtype=float), bins=bins)

    fig = _figure((10, 4))
    ax_hist, ax_box = fig.subplots(1, 2, width_ratios=(2, 1))
    for label, values in groups:
        ax_hist.hist(values, bins=edges, alpha=0.55, label=f"{label} (n={len(values)})")
    ax_hist.set_xlabel(metric)
    ax_hist.set_ylabel("traversals")
    ax_hist.legend(title=by)
    ax_box.boxplot([values for _, values in groups], tick_labels=[label for label, _ in groups])
    ax_box.set_xlabel(by)
    ax_box.set_ylabel(metric)
    for ax in (ax_hist, ax_box):
        ax.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)


def plot_metric_overlay(
    df: pd.DataFrame,
    metrics: Mapping[str, str],
    by: str = "contact",
    marks: Mapping[str, Mapping[str, float]] | None = None,
    bins: int = 15,
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """One panel per metric: the groups' histograms overlaid (step outlines on light fills,
    shared bins), each group's mean as a solid vertical line and, where given, reference
    values (e.g. a published mean) as dashed lines.

    Args:
        df: one row per traversal, with the ``metrics`` columns and ``by``.
        metrics: column -> axis label (with unit); columns without finite values are skipped.
        by: column whose values form the groups (coloured by :func:`contact_colors`).
        marks: metric -> {label -> value}: dashed reference lines; a label whose last
            word is a group's name takes its colour (``"published soft"``).
        bins: histogram bins per panel.
        title: optional figure title.
        png_path: where to save a PNG, if given.
    """
    missing = ({by} | set(metrics)) - set(df.columns)
    if missing:
        raise ValueError(f"df lacks columns {sorted(missing)}")
    shown = [m for m in metrics if np.isfinite(df[m].astype(float)).any()]
    if not shown:
        raise ValueError(f"no finite values of {sorted(metrics)} to plot")
    groups = sorted(df[by].dropna().unique(), key=lambda g: (g != "rigid", str(g)))
    colors = contact_colors([str(g) for g in groups])
    fig = _figure((4.6 * len(shown), 3.8))
    axes = fig.subplots(1, len(shown), squeeze=False)[0]
    for ax, metric in zip(axes, shown, strict=True):
        values = df[metric].astype(float)
        finite = values[np.isfinite(values)]
        marked = dict((marks or {}).get(metric, {}))
        span = np.concatenate([finite.to_numpy(), np.array(list(marked.values()), dtype=float)])
        span_range = (span.min(), span.max()) if span.min() < span.max() else None
        edges = np.histogram_bin_edges(finite.to_numpy(), bins=bins, range=span_range)
        for g in groups:
            v = values[(df[by] == g) & np.isfinite(values)].to_numpy()
            if not len(v):
                continue
            color = colors[str(g)]
            ax.hist(v, bins=edges, color=color, alpha=0.25)
            ax.hist(
                v,
                bins=edges,
                color=color,
                histtype="step",
                linewidth=1.5,
                label=f"{g} (n={len(v)}), mean {v.mean():.3g}",
            )
            ax.axvline(v.mean(), color=color, linewidth=1.5)
        for label, value in marked.items():
            group = label.split()[-1] if label.split() else None
            ax.axvline(
                value,
                color=colors.get(group, "black"),
                linestyle="--",
                linewidth=1.5,
                label=f"{label} {value:.3g}",
            )
        ax.set_xlabel(metrics[metric])
        ax.set_ylabel("traversals")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)
