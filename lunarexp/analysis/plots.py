"""Report figures: joint torques, power, footfall diagram, metric distributions, training.

Every function builds a :class:`matplotlib.figure.Figure` on the Agg canvas directly
(no pyplot): nothing needs a display, no global backend is switched, and figures are
not kept alive by pyplot's registry. Each returns the Figure and, given ``png_path``,
also writes it as a PNG.

Conventions: time in s on the x axis; torque in N m; power in W. Colours follow the
report: joints yaw red, pitch blue, knee green; mechanical power blue, total red.
Contact models have their own colours (:data:`CONTACT_COLORS`), used where they share
axes. The ``*_by_leg``, ``*_stack``, ``*_overlay`` and training functions put contact
models next to each other, which is the comparison the report is about.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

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
    ax.set_ylabel("foot (bar = stance)")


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


CONTACT_COLORS = {"rigid": "0.25", "soft": "tab:orange", "soft_report": "tab:purple"}
"""Colour of each contact model where several share axes (rigid dark grey)."""
_MORE_CONTACT_COLORS = ("tab:cyan", "tab:brown", "tab:pink", "tab:olive")


def contact_colors(contacts: Sequence[str]) -> dict[str, str]:
    """:data:`CONTACT_COLORS` for known contact models, then further colours in order."""
    spare = iter(_MORE_CONTACT_COLORS * (1 + len(contacts) // len(_MORE_CONTACT_COLORS)))
    return {c: CONTACT_COLORS.get(c) or next(spare) for c in contacts}


def plot_joints_by_leg(
    columns: Mapping[str, tuple[np.ndarray, np.ndarray]],
    joint_names: Sequence[str],
    ylabel: str,
    robot_power: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    title: str | None = None,
    png_path: str | Path | None = None,
) -> Figure:
    """One panel per leg (rows) and per column (e.g. rigid | soft): the leg's joints in the
    report's colours (yaw red, pitch blue, knee green). Every panel shares both axes, so
    the columns compare at a glance.

    Args:
        columns: column title -> ``(t_s, values)``, t_s (T,) in s, values (T, J) in the
            order of ``joint_names`` (T may differ between columns).
        joint_names: (J,) ``"<leg>_<kind>"`` names (the robot's, e.g. ``"fl_yaw"``); legs
            are drawn top to bottom in order of first appearance.
        ylabel: label of the leg panels' y axis, with its unit.
        robot_power: optional column title -> ``(mech_w, total_w)``, (T,) each, W per
            robot: a first row with mechanical (blue) and total (red) power.
        title: optional figure title.
        png_path: where to save a PNG, if given.
    """
    if not columns:
        raise ValueError("plot_joints_by_leg needs at least one column")
    legs: list[str] = []
    kinds = []
    for name in joint_names:
        leg, _, kind = name.rpartition("_")
        if kind not in JOINT_KIND_COLORS or not leg:
            raise ValueError(f"joint name {name!r} is not <leg>_<kind> with kind in {sorted(JOINT_KIND_COLORS)}")
        kinds.append(kind)
        if leg not in legs:
            legs.append(leg)
    for label, (t, values) in columns.items():
        if np.shape(values) != (len(_as_time(t)), len(joint_names)):
            raise ValueError(f"column {label!r}: values must be (T, {len(joint_names)}), got {np.shape(values)}")
    top = 1 if robot_power else 0
    fig = _figure((6.0 * len(columns), 1.9 * (len(legs) + top) + 1.0))
    axes = fig.subplots(len(legs) + top, len(columns), sharex=True, squeeze=False)
    for col, (label, (t, values)) in enumerate(columns.items()):
        t = _as_time(t)
        values = np.asarray(values, dtype=float)
        if robot_power:
            ax = axes[0, col]
            mech, total = (np.asarray(v, dtype=float) for v in robot_power[label])
            ax.plot(t, mech, color=MECH_COLOR, linewidth=1.0, label="mechanical")
            ax.plot(t, total, color=TOTAL_COLOR, linewidth=1.0, label="total")
            ax.set_ylabel("robot (W)")
            ax.set_title(label)
            if col == 0:
                ax.legend(loc="upper left", fontsize="small", title="per robot")
        for j, (name, kind) in enumerate(zip(joint_names, kinds)):
            ax = axes[top + legs.index(name.rpartition("_")[0]), col]
            ax.plot(t, values[:, j], color=JOINT_KIND_COLORS[kind], linewidth=1.0)
        if not robot_power:
            axes[0, col].set_title(label)
        axes[-1, col].set_xlabel("time (s)")
    for row, leg in enumerate(legs):
        axes[top + row, 0].set_ylabel(f"{leg}: {ylabel}")
    _share_y(axes[top:])
    if robot_power:
        _share_y(axes[:1])
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    handles = [Line2D([], [], color=c, label=k) for k, c in JOINT_KIND_COLORS.items()]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), title="joints")
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)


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
    for ax, (label, (t, contact)) in zip(axes, rows.items()):
        t = _as_time(t)
        c = np.asarray(contact)
        if c.dtype != bool or c.shape != (len(t), len(feet)):
            raise ValueError(f"row {label!r}: contact must be bool ({len(t)}, {len(feet)}), got {c.dtype} {c.shape}")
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
    for ax, metric in zip(axes, shown):
        values = df[metric].astype(float)
        finite = values[np.isfinite(values)]
        marked = dict((marks or {}).get(metric, {}))
        span = np.concatenate([finite.to_numpy(), np.array(list(marked.values()), dtype=float)])
        edges = np.histogram_bin_edges(finite.to_numpy(), bins=bins,
                                       range=(span.min(), span.max()) if span.min() < span.max() else None)
        for g in groups:
            v = values[(df[by] == g) & np.isfinite(values)].to_numpy()
            if not len(v):
                continue
            color = colors[str(g)]
            ax.hist(v, bins=edges, color=color, alpha=0.25)
            ax.hist(v, bins=edges, color=color, histtype="step", linewidth=1.5,
                    label=f"{g} (n={len(v)}), mean {v.mean():.3g}")
            ax.axvline(v.mean(), color=color, linewidth=1.5)
        for label, value in marked.items():
            group = label.split()[-1] if label.split() else None
            ax.axvline(value, color=colors.get(group, "black"), linestyle="--", linewidth=1.5,
                       label=f"{label} {value:.3g}")
        ax.set_xlabel(metrics[metric])
        ax.set_ylabel("traversals")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="small")
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)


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
    for ax, term in zip(axes.flat, terms):
        sub = df[df["term"] == term]
        for (g, _), run in sub.groupby([by, line], sort=True):
            ax.plot(run["iteration"], run["value"], color=colors[str(g)], linewidth=1.0)
        ax.set_title(term, fontsize="medium")
        ax.grid(True, alpha=0.3)
    for ax in axes.flat[len(terms):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("iteration")
    handles = [Line2D([], [], color=colors[str(g)], label=str(g)) for g in groups]
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles))
    if title:
        fig.suptitle(title)
    return _finish(fig, png_path)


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
