"""Report figures from the database: per-rollout traces and per-traversal distributions.

File names say what and which: ``torques_<contact>_<scenario>_rollout<id>.png``,
``power_...``, ``footfall_...`` and ``dist_<scenario>_<metric>.png``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from sqlalchemy import Connection

from lunarexp.analysis.plots import plot_distributions, plot_footfall, plot_joint_torques, plot_power
from lunarexp.report.queries import foot_series, joint_series, robot_power_series
from lunarexp.report.tables import FOOT_NAMES
from lunarexp.robot.model import JOINT_NAMES, LEGS

DISTRIBUTION_METRICS = ("total_energy_j", "mcot", "distance_m")


def first_rollouts(rollouts: pd.DataFrame) -> pd.DataFrame:
    """The first traversal (lowest seed, run id, index) of each contact and scenario."""
    ordered = rollouts.sort_values(["contact", "scenario", "seed", "run_id", "traversal_index"])
    return ordered.groupby(["contact", "scenario"], sort=True).head(1)


def _joint_order(names: list[str]) -> list[str]:
    known = [n for n in JOINT_NAMES if n in names]
    return known + sorted(set(names) - set(known))


def plot_rollout(conn: Connection, rollout: pd.Series, out_dir: Path) -> list[Path]:
    """Joint torques, robot power and footfall of one rollout (a row of
    :func:`lunarexp.report.queries.select_rollouts`); returns the PNGs written."""
    rid = int(rollout["rollout_id"])
    dt_s = float(rollout["dt_s"])
    stem = f"{rollout['contact']}_{rollout['scenario']}_rollout{rid}"
    label = (f"{rollout['contact']}, {rollout['scenario']}, run {rollout['run_id']} "
             f"(seed {rollout['seed']}), traversal {rollout['traversal_index']}")
    written = []
    joints = joint_series(conn, rid)
    if not joints.empty:
        order = _joint_order(joints["joint"].unique().tolist())
        torque = joints.pivot(index="step", columns="joint", values="torque_nm")[order]
        kinds = joints.drop_duplicates("joint").set_index("joint")["joint_kind"][order].tolist()
        path = out_dir / f"torques_{stem}.png"
        plot_joint_torques(torque.index.to_numpy() * dt_s, torque.to_numpy(float), kinds,
                           joint_names=order, title=f"Joint torques: {label}", png_path=path)
        written.append(path)
        power = robot_power_series(conn, rid)
        path = out_dir / f"power_{stem}.png"
        plot_power(power["step"].to_numpy() * dt_s, power["mech_w"].to_numpy(float),
                   power["total_w"].to_numpy(float), n_joints=len(order),
                   title=f"Power per robot: {label}", png_path=path)
        written.append(path)
    feet = foot_series(conn, rid)
    if not feet.empty and set(FOOT_NAMES) <= set(feet["foot"]):
        wide = feet.pivot(index="step", columns="foot", values="contact")[list(FOOT_NAMES)]
        contact = wide.astype(float).fillna(0.0).to_numpy() > 0.5
        path = out_dir / f"footfall_{stem}.png"
        plot_footfall(wide.index.to_numpy() * dt_s, contact, feet=LEGS,
                      title=f"Footfall: {label}", png_path=path)
        written.append(path)
    return written


def plot_metric_distributions(rollouts: pd.DataFrame, out_dir: Path) -> list[Path]:
    """Histogram and box plot per scenario of each of :data:`DISTRIBUTION_METRICS`
    across traversals, grouped by contact model; metrics without finite values are skipped."""
    written = []
    for scenario, grp in rollouts.groupby("scenario", sort=True):
        for metric in DISTRIBUTION_METRICS:
            if not np.isfinite(grp[metric].astype(float)).any():
                continue
            path = out_dir / f"dist_{scenario}_{metric}.png"
            plot_distributions(grp, metric, by="contact", title=f"{metric}, scenario '{scenario}'",
                               png_path=path)
            written.append(path)
    return written


def write_figures(conn: Connection, rollouts: pd.DataFrame, out_dir: Path,
                  rollout_ids: list[int] | None = None) -> list[Path]:
    """All report figures into ``out_dir``: traces of the named rollouts (default: the
    first of each contact and scenario) and the distributions; returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if rollout_ids:
        chosen = rollouts[rollouts["rollout_id"].isin(rollout_ids)]
    else:
        chosen = first_rollouts(rollouts)
    written = []
    for _, row in chosen.iterrows():
        written += plot_rollout(conn, row, out_dir)
    return written + plot_metric_distributions(rollouts, out_dir)
