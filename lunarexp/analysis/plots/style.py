"""Colours and canvas shared by the report figures.

Every figure is a :class:`matplotlib.figure.Figure` on the Agg canvas directly (no
pyplot): nothing needs a display, no global backend is switched, and figures are not kept
alive by pyplot's registry. Each plotting function returns the Figure and, given
``png_path``, also writes it as a PNG of :data:`PNG_DPI` dots per inch.

Colours follow the report: joints yaw red, pitch blue, knee green; mechanical power blue,
total red. Contact models have their own colours (:data:`CONTACT_COLORS`), used where
they share axes. Time is a non-empty (T,) array in s.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

JOINT_KIND_COLORS = {"yaw": "tab:red", "pitch": "tab:blue", "knee": "tab:green"}
"""Report convention for joint torque plots."""

MECH_COLOR = "tab:blue"
TOTAL_COLOR = "tab:red"
PNG_DPI = 100

CONTACT_COLORS = {"rigid": "0.25", "soft": "tab:orange", "soft_report": "tab:purple"}
"""Colour of each contact model where several share axes (rigid dark grey)."""

_MORE_CONTACT_COLORS = ("tab:cyan", "tab:brown", "tab:pink", "tab:olive")


def contact_colors(contacts: Sequence[str]) -> dict[str, str]:
    """:data:`CONTACT_COLORS` for known contact models, then further colours in order."""
    spare = iter(_MORE_CONTACT_COLORS * (1 + len(contacts) // len(_MORE_CONTACT_COLORS)))
    return {c: CONTACT_COLORS.get(c) or next(spare) for c in contacts}


def _share_y(axes: np.ndarray) -> None:
    """One y range, the union of theirs, for every panel of ``axes``."""
    flat = list(np.asarray(axes).flat)
    lo = min(ax.get_ylim()[0] for ax in flat)
    hi = max(ax.get_ylim()[1] for ax in flat)
    for ax in flat:
        ax.set_ylim(lo, hi)


def _figure(size_in: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size_in, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _finish(fig: Figure, png_path: str | Path | None) -> Figure:
    if png_path is not None:
        fig.savefig(png_path, format="png", dpi=PNG_DPI)
    return fig


def _as_time(t_s: np.ndarray) -> np.ndarray:
    t = np.asarray(t_s, dtype=float)
    if t.ndim != 1 or len(t) == 0:
        raise ValueError(f"t_s must be a non-empty (T,) array, got shape {t.shape}")
    return t
