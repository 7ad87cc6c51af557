"""Training curves against the PPO iteration, contact models side by side.

Conventions: ``df`` is a long frame, one row per run and iteration (and reward term);
one line per run (``line`` column), panels or colours per group (``by`` column, rigid
first); every panel shares the iteration axis, and in :func:`plot_training_curves` each
row (one quantity) shares its y axis too.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from lunarexp.analysis.plots.style import _figure, _finish, _share_y, contact_colors


def plot_training_curves(
    df: pd.DataFrame,
    quantities: Mapping[str, str],
    by: str = "contact",
    line: str = "run_label",
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """Training curves: one row per quantity, one column per group (e.g. rigid | soft),
    one line per run; rows share their y axis and every panel the iteration axis.

    Args:
        df: long frame with ``iteration``, ``by``, ``line`` and the ``quantities`` columns.
        quantities: column -> y label (with unit); all-NaN columns are skipped.
        by: column whose values are the panel columns.
        line: column naming the run of each row (one line per value).
        title: optional figure title.
        png_path: where to save a PNG, if given.
    """
    missing = ({"iteration", by, line} | set(quantities)) - set(df.columns)
    if missing:
        raise ValueError(f"df lacks columns {sorted(missing)}")
    shown = [q for q in quantities if df[q].notna().any()]
    if not shown:
        raise ValueError(f"no values of {sorted(quantities)} to plot")
    groups = sorted(df[by].unique(), key=lambda g: (g != "rigid", str(g)))
    fig = _figure((5.0 * len(groups), 2.3 * len(shown) + 0.8))
    axes = fig.subplots(len(shown), len(groups), sharex=True, squeeze=False)
    for col, g in enumerate(groups):
        sub = df[df[by] == g]
        for row, q in enumerate(shown):
            ax = axes[row, col]
            for name, run in sub.groupby(line, sort=True):
                ax.plot(run["iteration"], run[q], linewidth=1.0, label=str(name))
            ax.grid(True, alpha=0.3)
            if col == 0:
                ax.set_ylabel(quantities[q])
        axes[0, col].set_title(str(g))
        axes[0, col].legend(fontsize="small")
        axes[-1, col].set_xlabel("iteration")
    for row in axes:
        _share_y(row)
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)


def plot_reward_terms(
    df: pd.DataFrame,
    by: str = "contact",
    line: str = "run_label",
    ncols: int = 4,
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """One panel per reward term, value against iteration, one line per run coloured by
    group (:func:`contact_colors`), so rigid and soft runs share each term's axes.

    Args:
        df: long frame with ``iteration``, ``term``, ``value``, ``by`` and ``line``.
        by: column whose values colour the lines.
        line: column naming the run of each row.
        ncols: panels per row.
        title: optional figure title.
        png_path: where to save a PNG, if given.
    """
    missing = {"iteration", "term", "value", by, line} - set(df.columns)
    if missing:
        raise ValueError(f"df lacks columns {sorted(missing)}")
    terms = list(dict.fromkeys(df["term"]))
    if not terms:
        raise ValueError("no reward terms to plot")
    groups = sorted(df[by].unique(), key=lambda g: (g != "rigid", str(g)))
    colors = contact_colors([str(g) for g in groups])
    ncols = min(ncols, len(terms))
    nrows = -(-len(terms) // ncols)
    fig = _figure((3.6 * ncols, 2.3 * nrows + 0.8))
    axes = fig.subplots(nrows, ncols, sharex=True, squeeze=False)
    for ax, term in zip(axes.flat, terms, strict=False):  # the grid's surplus axes are hidden below
        sub = df[df["term"] == term]
        for (g, _), run in sub.groupby([by, line], sort=True):
            ax.plot(run["iteration"], run["value"], color=colors[str(g)], linewidth=1.0)
        ax.set_title(term, fontsize="medium")
        ax.grid(True, alpha=0.3)
    for ax in axes.flat[len(terms) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("iteration")
    handles = [Line2D([], [], color=colors[str(g)], label=str(g)) for g in groups]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles))
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)
