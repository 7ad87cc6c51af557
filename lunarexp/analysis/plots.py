"""Report figures: joint torques, power, footfall diagram, metric distributions.

Every function builds a :class:`matplotlib.figure.Figure` on the Agg canvas directly
(no pyplot): nothing needs a display, no global backend is switched, and figures are
not kept alive by pyplot's registry. Each returns the Figure and, given ``png_path``,
also writes it as a PNG.

Conventions: time in s on the x axis; torque in N m; power in W. Colours follow the
report: joints yaw red, pitch blue, knee green; mechanical power blue, total red.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from lunarexp.analysis.gait import FEET

JOINT_KIND_COLORS = {"yaw": "tab:red", "pitch": "tab:blue", "knee": "tab:green"}
"""Report convention for joint torque plots."""

MECH_COLOR = "tab:blue"
TOTAL_COLOR = "tab:red"
_LEG_LINESTYLES = ("-", "--", "-.", ":")
PNG_DPI = 100


def plot_joint_torques(
    t_s: np.ndarray,
    torque_nm: np.ndarray,
    joint_kinds: Sequence[str],
    joint_names: Sequence[str] | None = None,
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """Joint torques against time, coloured by joint kind (yaw red, pitch blue, knee green).

    Joints of the same kind are told apart by line style, in order of appearance (with
    the usual leg-major order fl, fr, rl, rr that is one style per leg).

    Args:
        t_s: (T,) time, s.
        torque_nm: (T, J) joint torque, N m.
        joint_kinds: (J,) "yaw", "pitch" or "knee" per joint.
        joint_names: (J,) legend labels (e.g. "fl_yaw"); default "joint i (kind)".
        title: optional figure title.
        png_path: where to save a PNG, if given.
    """
    t = _as_time(t_s)
    torque = np.asarray(torque_nm, dtype=float)
    if torque.ndim != 2 or torque.shape[0] != len(t):
        raise ValueError(f"torque_nm must be (T, J) with T = {len(t)}, got {torque.shape}")
    n_joints = torque.shape[1]
    if len(joint_kinds) != n_joints:
        raise ValueError(f"need {n_joints} joint_kinds, got {len(joint_kinds)}")
    unknown = set(joint_kinds) - set(JOINT_KIND_COLORS)
    if unknown:
        raise ValueError(f"unknown joint kinds {sorted(unknown)}; use {sorted(JOINT_KIND_COLORS)}")
    if joint_names is None:
        joint_names = [f"joint {j} ({kind})" for j, kind in enumerate(joint_kinds)]
    elif len(joint_names) != n_joints:
        raise ValueError(f"need {n_joints} joint_names, got {len(joint_names)}")

    fig = _figure((10, 4.5))
    ax = fig.add_subplot()
    seen = dict.fromkeys(JOINT_KIND_COLORS, 0)
    for j, (kind, name) in enumerate(zip(joint_kinds, joint_names)):
        style = _LEG_LINESTYLES[seen[kind] % len(_LEG_LINESTYLES)]
        seen[kind] += 1
        ax.plot(t, torque[:, j], color=JOINT_KIND_COLORS[kind], linestyle=style, linewidth=0.9, label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("joint torque (N m)")
    ax.grid(True, alpha=0.3)
    ax.legend(ncol=4, fontsize="small", loc="upper right")
    if title:
        ax.set_title(title)
    return _finish(fig, png_path)


def plot_power(
    t_s: np.ndarray,
    mech_w_robot: np.ndarray,
    total_w_robot: np.ndarray,
    n_joints: int = 12,
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """Robot mechanical (blue) and total (red) power against time.

    Args:
        t_s: (T,) time, s.
        mech_w_robot: (T,) mechanical power summed over the joints, W.
        total_w_robot: (T,) total power (mechanical + losses) summed over the joints, W.
        n_joints: number of joints summed, for the label.
        title: optional figure title.
        png_path: where to save a PNG, if given.
    """
    t = _as_time(t_s)
    mech = np.asarray(mech_w_robot, dtype=float)
    total = np.asarray(total_w_robot, dtype=float)
    if mech.shape != t.shape or total.shape != t.shape:
        raise ValueError(f"power traces must be (T,) = {t.shape}, got {mech.shape} and {total.shape}")
    fig = _figure((10, 4))
    ax = fig.add_subplot()
    ax.plot(t, mech, color=MECH_COLOR, linewidth=1.0, label="mechanical")
    ax.plot(t, total, color=TOTAL_COLOR, linewidth=1.0, label="total")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("power per robot (W)")
    ax.grid(True, alpha=0.3)
    ax.legend(title=f"per robot (sum of {n_joints} joints)", loc="upper right")
    if title:
        ax.set_title(title)
    return _finish(fig, png_path)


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
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    fig = _figure((10, 0.5 * len(feet) + 1.5))
    ax = fig.add_subplot()
    for row, name in enumerate(feet):
        padded = np.concatenate([[False], c[:, row], [False]])
        edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
        starts, stops = edges[::2], edges[1::2]
        bars = [(t[a], t[b - 1] + dt - t[a]) for a, b in zip(starts, stops)]
        y = len(feet) - 1 - row
        ax.broken_barh(bars, (y - 0.4, 0.8), facecolors="0.2")
    ax.set_yticks(range(len(feet)), labels=list(reversed(feet)))
    ax.set_ylim(-0.6, len(feet) - 0.4)
    ax.set_xlim(t[0], t[-1] + dt)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("foot (bar = stance)")
    if title:
        ax.set_title(title)
    return _finish(fig, png_path)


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
    groups = [(str(key), grp[metric].to_numpy(dtype=float)) for key, grp in data.groupby(by, sort=True)]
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
