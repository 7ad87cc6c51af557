"""Joint torque and power traces against time.

:func:`plot_joint_torques` and :func:`plot_power` draw one rollout's traces;
:func:`plot_joints_by_leg` puts contact models side by side, one panel per leg and
column, on shared axes. Conventions: time in s on the x axis; torque in N m; power in W,
per robot (summed over the joints); joint names ``"<leg>_<kind>"`` with kind yaw, pitch
or knee, coloured as in :mod:`.style`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from lunarexp.analysis.plots.style import (
    JOINT_KIND_COLORS,
    MECH_COLOR,
    TOTAL_COLOR,
    _as_time,
    _figure,
    _finish,
    _share_y,
)

_LEG_LINESTYLES = ("-", "--", "-.", ":")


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
    for j, (kind, name) in enumerate(zip(joint_kinds, joint_names, strict=True)):
        style = _LEG_LINESTYLES[seen[kind] % len(_LEG_LINESTYLES)]
        seen[kind] += 1
        ax.plot(
            t,
            torque[:, j],
            color=JOINT_KIND_COLORS[kind],
            linestyle=style,
            linewidth=0.9,
            label=name,
        )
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
        raise ValueError(
            f"power traces must be (T,) = {t.shape}, got {mech.shape} and {total.shape}"
        )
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
            raise ValueError(
                f"joint name {name!r} is not <leg>_<kind> with kind in {sorted(JOINT_KIND_COLORS)}"
            )
        kinds.append(kind)
        if leg not in legs:
            legs.append(leg)
    for label, (t, values) in columns.items():
        if np.shape(values) != (len(_as_time(t)), len(joint_names)):
            raise ValueError(
                f"column {label!r}: values must be (T, {len(joint_names)}), got {np.shape(values)}"
            )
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
        for j, (name, kind) in enumerate(zip(joint_names, kinds, strict=True)):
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
