"""Footfall diagrams: one row per foot, a dark bar over every stance interval.

Conventions: ``contact`` is (T, F) bool stance flags (as in :mod:`lunarexp.analysis.gait`)
against evenly spaced time in s; the first foot is drawn on top; each sample holds for one
sample period, so a stance run of samples i..k spans t[i] to t[k] + dt.
:func:`plot_footfall_stack` stacks several diagrams (e.g. rigid above soft) on one time
axis.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from lunarexp.analysis.gait import FEET
from lunarexp.analysis.plots.style import _as_time, _figure, _finish


def plot_footfall(
    t_s: np.ndarray,
    contact: np.ndarray,
    feet: Sequence[str] = FEET,
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """Footfall diagram: one row per foot, a dark bar over every stance interval.

    A stance run of samples i..k is drawn from t[i] to t[k] + dt (each sample holds for
    one sample period, dt the median spacing of ``t_s``).

    Args:
        t_s: (T,) time, s, evenly spaced.
        contact: (T, F) stance flags.
        feet: (F,) row labels, top to bottom.
        title: optional figure title.
        png_path: where to save a PNG, if given.
    """
    t = _as_time(t_s)
    c = np.asarray(contact)
    if c.dtype != bool or c.ndim != 2 or c.shape[0] != len(t):
        raise ValueError(f"contact must be bool (T, F) with T = {len(t)}, got {c.dtype} {c.shape}")
    if len(feet) != c.shape[1]:
        raise ValueError(f"need {c.shape[1]} foot names, got {len(feet)}")
    fig = _figure((10, 0.5 * len(feet) + 1.5))
    ax = fig.add_subplot()
    _draw_footfall(ax, t, c, feet)
    ax.set_xlabel("time (s)")
    if title:
        ax.set_title(title)
    return _finish(fig, png_path)


def _draw_footfall(ax, t: np.ndarray, c: np.ndarray, feet: Sequence[str]) -> None:
    """Stance bars of (T, F) ``c`` against ``t`` on ``ax``, first foot on top."""
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    for row in range(len(feet)):
        padded = np.concatenate([[False], c[:, row], [False]])
        edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
        starts, stops = edges[::2], edges[1::2]
        bars = [(t[a], t[b - 1] + dt - t[a]) for a, b in zip(starts, stops, strict=True)]
        y = len(feet) - 1 - row
        ax.broken_barh(bars, (y - 0.4, 0.8), facecolors="0.2")
    ax.set_yticks(range(len(feet)), labels=list(reversed(feet)))
    ax.set_ylim(-0.6, len(feet) - 0.4)
    ax.set_xlim(t[0], t[-1] + dt)
    ax.set_ylabel("foot (bar = stance)")


def plot_footfall_stack(
    rows: Mapping[str, tuple[np.ndarray, np.ndarray]],
    feet: Sequence[str] = FEET,
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """Footfall diagrams one above the other (e.g. rigid above soft) on one time axis.

    Args:
        rows: panel title -> ``(t_s, contact)``, t_s (T,) evenly spaced, contact (T, F)
            bool stance flags (T may differ between panels).
        feet: (F,) foot labels, top to bottom.
        title: optional figure title.
        png_path: where to save a PNG, if given.
    """
    if not rows:
        raise ValueError("plot_footfall_stack needs at least one row")
    fig = _figure((10, (0.45 * len(feet) + 0.9) * len(rows) + 0.6))
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, (t, contact)) in zip(axes, rows.items(), strict=True):
        t = _as_time(t)
        c = np.asarray(contact)
        if c.dtype != bool or c.shape != (len(t), len(feet)):
            raise ValueError(
                f"row {label!r}: contact must be bool ({len(t)}, {len(feet)}), "
                f"got {c.dtype} {c.shape}"
            )
        _draw_footfall(ax, t, c, feet)
        ax.set_title(label, loc="left", fontsize="medium")
        ax.grid(True, axis="x", alpha=0.3)
    lo = min(ax.get_xlim()[0] for ax in axes)
    hi = max(ax.get_xlim()[1] for ax in axes)
    axes[0].set_xlim(lo, hi)
    axes[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)
