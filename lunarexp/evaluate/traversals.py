"""Evaluation traversals (report): a deterministic policy walks each scenario's command on
gently sloped terrain; every control step of every joint and foot goes to the database.

Per scenario, ``scale.eval_traversals`` traversals run side by side as environments of one
batch, seeded by ``seed + eval.seed_offset`` (commands, start poses, terrain; the same for
both contact models, so traversal i of a rigid run and of its soft twin are a pair). Commands
are fixed in the base frame for the whole traversal: vx = speed, vy ~ U[-f, f] x speed,
yaw rate ~ U[-y, y]. The terrain has one amplitude everywhere (``eval.terrain_difficulty``),
and each start pose is drawn so that the commanded path, tracked perfectly, stays at least
``start_poses.EDGE_MARGIN_M`` inside the part of it that the edge fade leaves untouched
(:mod:`lunarexp.evaluate.start_poses`); ``rollouts.start_x_m``, ``start_y_m``,
``start_yaw_rad`` hold it. Rigid feet slide with ``eval.friction`` (0.3; null: training's
randomisation), recorded in ``rollouts.friction`` (soft: the ground under the soil's).
A traversal that falls (terminates) is recorded up to the fall and
flagged ``fell``; one whose simulation diverges is recorded up to the step before and
flagged ``diverged``; the environment's automatic reset is never recorded.

Samples are at the control rate (``dt_s`` = 1 / control_hz). ``torque_nm`` and
``qdot_rad_s`` are read at the end of each control step; the torque and power columns
(``power_mech_w``, ``power_net_w``, ``torque_abs_mean_nm``, ``torque_sq_mean_nm2``,
``torque_abs_max_nm``) are, with ``eval.power_sampling = physics`` (default), interval means
(and the peak) over the step's physics substeps, read the same way for both contact models;
with ``step_end`` they are the step-end reading. Energies and MCOT integrate those means,
and ``power_loss_w`` is the loss model on them (it is linear in P_mech and tau^2). Each foot
sample says whether the foot touched the rigid ground under the soil during the step
(``bottomed``; never on rigid ground).

Stance (``foot_samples.contact``) is one rule for both contact models, applied to the
recorded vertical foot force of the whole traversal (``eval.stance``;
:func:`lunarexp.analysis.gait.stance_from_force`). ``distance_m`` is the length of the
low-passed base path (``eval.distance_window_s``; :func:`lunarexp.analysis.metrics.distance_m`),
so body sway does not count as distance; ``path_length_m`` keeps the raw polyline.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lunarexp.analysis.gait import StanceRule, stance_from_force
from lunarexp.analysis.metrics import (
    commanded_distance_m,
    distance_m,
    mcot,
    net_tracking_error,
    path_length_m,
    traversal_metrics,
)
from lunarexp.analysis.power import (
    DT50M,
    JOINT_MEAN_COLUMNS,
    JointIntervalMeans,
    motor_power_from_means,
)
from lunarexp.config import option_value
from lunarexp.db import store_rollouts
from lunarexp.evaluate.driver import drive, setup_scenario
from lunarexp.progress import progress_bar
from lunarexp.robot.model import FOOT_NAMES, JOINT_KINDS, JOINT_NAMES, LEGS


@dataclass
class Trace:
    """One scenario's recorded arrays, (N, T, ...) over N traversals and T steps."""

    commands: np.ndarray  # (N, 3) targets
    cmd_xy: np.ndarray  # (N, T, 2) planar command in force (the target ramped in), m/s
    torque_nm: np.ndarray  # (N, T, 12), at each step's end
    qdot_rad_s: np.ndarray  # (N, T, 12), at each step's end
    joint_means: dict[str, np.ndarray]  # JOINT_MEAN_COLUMNS -> (N, T, 12)
    power_sampling: str  # "physics" or "step_end": how joint_means were read
    base_xy_m: np.ndarray  # (N, T + 1, 2), including the start
    v_xy_base: np.ndarray  # (N, T, 2)
    foot_pos_m: np.ndarray  # (N, T, 4, 3)
    foot_force_n: np.ndarray  # (N, T, 4)
    foot_contact: np.ndarray  # (N, T, 4) bool
    sinkage_m: np.ndarray | None  # (N, T, 4), soft only
    bottomed: np.ndarray  # (N, T, 4) bool: touched the ground under the soil (soft)
    slip_m_s: np.ndarray  # (N, T, 4)
    length: np.ndarray  # (N,) steps recorded (up to a fall or a divergence)
    fell: np.ndarray  # (N,) bool
    diverged: np.ndarray  # (N,) bool
    dt_s: float
    start_xy_m: np.ndarray  # (N, 2) world x, y of the base at the start
    start_yaw_rad: np.ndarray  # (N,) heading at the start
    friction: np.ndarray  # (N,) sliding friction (rigid: feet; soft: ground under the soil)


def run_scenario(cfg, policy, scenario, n: int, seed: int, progress=None) -> Trace:
    """Roll out ``n`` traversals of one scenario with a deterministic ``policy``."""
    sc = setup_scenario(cfg, scenario, n, seed)
    env, steps = sc.env, sc.steps
    dt = env.control_dt
    sampling = option_value(cfg.eval.power_sampling)
    env.measure_physics_rate = sampling == "physics"
    step_end = JointIntervalMeans((n, 12))

    tr = Trace(
        commands=sc.commands,
        cmd_xy=np.zeros((n, steps, 2)),
        torque_nm=np.zeros((n, steps, 12)),
        qdot_rad_s=np.zeros((n, steps, 12)),
        joint_means={k: np.zeros((n, steps, 12)) for k in JOINT_MEAN_COLUMNS},
        power_sampling=sampling,
        base_xy_m=np.zeros((n, steps + 1, 2)),
        v_xy_base=np.zeros((n, steps, 2)),
        foot_pos_m=np.zeros((n, steps, 4, 3)),
        foot_force_n=np.zeros((n, steps, 4)),
        foot_contact=np.zeros((n, steps, 4), bool),
        sinkage_m=np.zeros((n, steps, 4)) if env.contact.granular else None,
        bottomed=np.zeros((n, steps, 4), bool),
        slip_m_s=np.zeros((n, steps, 4)),
        length=np.full(n, steps),
        fell=np.zeros(n, bool),
        diverged=np.zeros(n, bool),
        dt_s=dt,
        start_xy_m=env.start_xy_m.copy(),
        start_yaw_rad=env.start_yaw_rad.copy(),
        friction=env.friction.copy(),
    )
    tr.base_xy_m[:, 0] = env.base_pos_w[:, :2]
    alive = np.ones(n, bool)
    for t, rec in enumerate(drive(env, policy, sc.obs, steps)):
        snap = rec.snapshot
        tr.cmd_xy[:, t] = snap.cmd[:, :2]
        tr.torque_nm[:, t] = snap.torque_nm
        tr.qdot_rad_s[:, t] = snap.qdot
        means = rec.joint_means
        if means is None:  # the step-end reading as an interval of one sample
            step_end.reset()
            step_end.add(snap.torque_nm, snap.qdot)
            means = step_end.means()
        for key, value in means.items():
            tr.joint_means[key][:, t] = value
        tr.bottomed[:, t] = rec.foot_bottomed
        tr.v_xy_base[:, t] = snap.base_linvel_b[:, :2]
        tr.foot_pos_m[:, t] = rec.foot_pos_w
        tr.base_xy_m[:, t + 1] = rec.base_pos_w[:, :2]
        tr.foot_force_n[:, t] = rec.foot_normal_force_n
        tr.slip_m_s[:, t] = rec.foot_slip_m_s
        if rec.foot_sinkage_m is not None:
            tr.sinkage_m[:, t] = rec.foot_sinkage_m
        newly = rec.terminated & alive
        tr.fell[newly] = True
        tr.length[newly] = t + 1
        alive &= ~newly
        # This step's state is not physical: keep the samples before it only.
        broke = rec.diverged & alive
        tr.diverged[broke] = True
        tr.length[broke] = t
        alive &= ~broke
        if progress is not None:
            progress.update(1)
        if not alive.any():
            break
    # Stance needs the whole force trace (minimum phase durations): judged once, per traversal.
    rule = StanceRule.from_config(cfg.eval.stance)
    for i in range(n):
        T = int(tr.length[i])
        tr.foot_contact[i, :T] = stance_from_force(tr.foot_force_n[i, :T], dt, rule)
    return tr


def _rollout_rows(cfg, tr: Trace, i: int, mass_kg: float):
    """The rollouts row and sample columns of traversal i."""
    T = int(tr.length[i])
    tau, qd = tr.torque_nm[i, :T], tr.qdot_rad_s[i, :T]
    means = {k: v[i, :T] for k, v in tr.joint_means.items()}
    power = motor_power_from_means(means["power_mech_w"], means["torque_sq_mean_nm2"], motor=DT50M)
    cmd_xy = tr.cmd_xy[i, :T]
    g = float(cfg.env.gravity_m_s2)
    if T == 0:  # diverged at its first step: nothing walked, nothing to normalise by
        nan = float("nan")
        metrics = {
            "distance_m": 0.0,
            "path_length_m": 0.0,
            "mech_energy_j": 0.0,
            "total_energy_j": 0.0,
            "mcot": nan,
            "tracking_error": nan,
            "net_tracking_error": nan,
        }
    else:
        metrics = traversal_metrics(
            tr.base_xy_m[i, 1 : T + 1],
            power["mech"],
            power["total"],
            cmd_xy,
            tr.v_xy_base[i, :T],
            tr.dt_s,
            mass_kg=mass_kg,
            gravity_m_s2=g,
        )
        # The path starts at the spawn point, one sample before the first step's position.
        path = tr.base_xy_m[i, : T + 1]
        metrics["distance_m"] = distance_m(path, tr.dt_s, float(cfg.eval.distance_window_s))
        metrics["path_length_m"] = path_length_m(path)
        metrics["mcot"] = mcot(metrics["mech_energy_j"], mass_kg, g, metrics["distance_m"])
        metrics["net_tracking_error"] = net_tracking_error(
            metrics["distance_m"], commanded_distance_m(cmd_xy, tr.dt_s)
        )
    steps = np.repeat(np.arange(T), 12)
    joints = {
        "step": steps,
        "joint": np.tile(np.array(JOINT_NAMES, dtype=object), T),
        "joint_kind": np.tile(np.array([k for _ in LEGS for k in JOINT_KINDS], dtype=object), T),
        "torque_nm": tau.ravel(),
        "qdot_rad_s": qd.ravel(),
        "power_mech_w": power["mech"].ravel(),
        "power_loss_w": power["loss"].ravel(),
        **{k: means[k].ravel() for k in JOINT_MEAN_COLUMNS if k != "power_mech_w"},
    }
    metrics["bottomed_fraction"] = float(tr.bottomed[i, :T].mean()) if T else float("nan")
    feet = None
    if cfg.eval.store_foot_samples:
        feet = {
            "step": np.repeat(np.arange(T), 4),
            "foot": np.tile(np.array(FOOT_NAMES, dtype=object), T),
            "contact": tr.foot_contact[i, :T].ravel(),
            "normal_force_n": tr.foot_force_n[i, :T].ravel(),
            "sinkage_m": (
                tr.sinkage_m[i, :T].ravel() if tr.sinkage_m is not None else np.full(T * 4, np.nan)
            ),
            "slip_speed_m_s": tr.slip_m_s[i, :T].ravel(),
            "bottomed": tr.bottomed[i, :T].ravel(),
            "foot_x_m": tr.foot_pos_m[i, :T, :, 0].ravel(),
            "foot_y_m": tr.foot_pos_m[i, :T, :, 1].ravel(),
            "foot_z_m": tr.foot_pos_m[i, :T, :, 2].ravel(),
        }
    return metrics, joints, feet, T


STORE_ROWS_PER_TRANSACTION = 50_000
"""Sample rows (joint plus foot) after which the traversals collected so far are written in
one transaction: short traversals share one (its fixed cost is then paid once for many),
long ones (a 50 s one has 40 000 rows) go one or two at a time, so the write lock is held
for a fraction of a second and a training that shares the SQLite file is not held up."""


def evaluate_run(
    cfg,
    policy,
    engine,
    run_id: int,
    mass_kg: float,
    progress: bool = True,
    evaluation_id: int | None = None,
) -> list[int]:
    """All scenarios of ``cfg.eval``; returns the stored rollout ids (``run_id``: the run
    whose policy walks; ``evaluation_id``: the ``evaluations`` row they belong to)."""
    n = int(cfg.scale.eval_traversals)
    if n == 0:
        return []
    seed = int(cfg.seed) + int(cfg.eval.seed_offset)
    ids: list[int] = []
    pending: list[tuple] = []
    pending_rows = 0
    bar = None
    if progress:
        total = sum(
            int(
                round(
                    float(sc.duration_s)
                    * float(cfg.scale.eval_duration_scale)
                    * float(cfg.env.control_hz)
                )
            )
            for sc in cfg.eval.scenarios
        )
        bar = progress_bar(
            total, f"evaluate {cfg.contact.name} ({n} traversals/scenario)", unit="step"
        )
    try:
        for k, scenario in enumerate(cfg.eval.scenarios):
            tr = run_scenario(cfg, policy, scenario, n, seed + 7919 * k, progress=bar)
            for i in range(n):
                metrics, joints, feet, T = _rollout_rows(cfg, tr, i, mass_kg)
                row = {
                    "run_id": run_id,
                    "evaluation_id": evaluation_id,
                    "scenario": str(scenario.name),
                    "index": i,
                    "eval_seed": seed + 7919 * k,
                    "cmd_vx_m_s": float(tr.commands[i, 0]),
                    "cmd_vy_m_s": float(tr.commands[i, 1]),
                    "cmd_yaw_rate_rad_s": float(tr.commands[i, 2]),
                    "duration_s": T * tr.dt_s,
                    "dt_s": tr.dt_s,
                    "fell": bool(tr.fell[i]),
                    "diverged": bool(tr.diverged[i]),
                    "power_sampling": tr.power_sampling,
                    "start_x_m": float(tr.start_xy_m[i, 0]),
                    "start_y_m": float(tr.start_xy_m[i, 1]),
                    "start_yaw_rad": float(tr.start_yaw_rad[i]),
                    "friction": float(tr.friction[i]),
                    **{key: float(v) for key, v in metrics.items()},
                }
                pending.append((row, joints, feet))
                pending_rows += len(joints["step"]) + (0 if feet is None else len(feet["step"]))
                if pending_rows >= STORE_ROWS_PER_TRANSACTION or i == n - 1:
                    ids.extend(store_rollouts(engine, pending))
                    pending, pending_rows = [], 0
    finally:
        if bar is not None:
            bar.close()
    return ids
