"""Reward terms: small pure functions over a frozen snapshot of one control step.

A term maps ``(snapshot, params) -> (N,)`` float64, one value per environment, *before*
its weight. Conventions: base frame = the robot base's body frame (x forward, z up);
commands are base-frame (vx, vy, yaw rate). Sign and scale come only from the weight in
``conf/reward/*.yaml``; ``lunarexp.rewards.RewardManager`` multiplies by the weight, by
the control period when ``reward.scale_by_dt``, and by the curriculum factor for the
smoothing group.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class StepSnapshot:
    """What the reward terms may read about one control step, batched over N envs."""

    cmd: np.ndarray
    """(N, 3) commanded base-frame vx (m/s), vy (m/s), yaw rate (rad/s)."""
    base_linvel_b: np.ndarray
    """(N, 3) base linear velocity in the base frame, m/s."""
    base_angvel_b: np.ndarray
    """(N, 3) base angular velocity in the base frame, rad/s."""
    projected_gravity_b: np.ndarray
    """(N, 3) unit gravity direction in the base frame; (0, 0, -1) when level."""
    q: np.ndarray
    """(N, 12) joint angles, rad."""
    qdot: np.ndarray
    """(N, 12) joint velocities, rad/s."""
    qddot: np.ndarray
    """(N, 12) joint accelerations over the control step (finite difference), rad/s^2."""
    torque_nm: np.ndarray
    """(N, 12) joint torques (actuator forces), Nm."""
    action: np.ndarray
    """(N, 12) policy action this step."""
    last_action: np.ndarray
    """(N, 12) policy action of the previous step."""
    q_min: np.ndarray
    """(12,) lower joint limits, rad."""
    q_max: np.ndarray
    """(12,) upper joint limits, rad."""
    undesired_contacts: np.ndarray
    """(N,) number of non-foot bodies touching the ground."""
    foot_touchdown: np.ndarray
    """(N, 4) bool: the foot made contact during this step and had none the step before."""
    foot_vel_w: np.ndarray
    """(N, 4, 3) foot velocity in the world frame, m/s, at the end of the step before
    touchdown (impact velocity)."""


@dataclass(frozen=True)
class TermParams:
    """Term parameters from the reward config."""

    lin_vel_sigma_sq: float = 0.25
    yaw_rate_sigma_sq: float = 0.25


TermFn = Callable[[StepSnapshot, TermParams], np.ndarray]

#: Registry of reward terms by name; config weights must name one of these.
TERMS: dict[str, TermFn] = {}


def term(name: str) -> Callable[[TermFn], TermFn]:
    def register(fn: TermFn) -> TermFn:
        if name in TERMS:
            raise ValueError(f"reward term {name!r} registered twice")
        TERMS[name] = fn
        return fn

    return register


@term("track_lin_vel")
def track_lin_vel(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """exp(-|v_cmd,xy - v_xy|^2 / sigma_sq), base frame."""
    err_sq = np.sum((s.cmd[:, :2] - s.base_linvel_b[:, :2]) ** 2, axis=1)
    return np.exp(-err_sq / p.lin_vel_sigma_sq)


@term("track_yaw_rate")
def track_yaw_rate(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """exp(-(yaw_rate_cmd - w_z)^2 / sigma_sq)."""
    return np.exp(-((s.cmd[:, 2] - s.base_angvel_b[:, 2]) ** 2) / p.yaw_rate_sigma_sq)


@term("flat_orientation")
def flat_orientation(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """|(0, 0, -1) - R^T (0, 0, -1)|^2: zero when level, 4 upside down."""
    level = np.array([0.0, 0.0, -1.0])
    return np.sum((level - s.projected_gravity_b) ** 2, axis=1)


@term("joint_limit_violation")
def joint_limit_violation(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """|max(0, q_min - q) + max(0, q - q_max)|^2, rad^2."""
    over = np.maximum(0.0, s.q_min - s.q) + np.maximum(0.0, s.q - s.q_max)
    return np.sum(over**2, axis=1)


@term("undesired_contact")
def undesired_contact(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """n_c: number of non-foot bodies in contact with the ground."""
    return s.undesired_contacts.astype(np.float64)


@term("foot_impact_velocity")
def foot_impact_velocity(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """sum over feet touching down this step of v_z^2, (m/s)^2."""
    return np.sum(np.where(s.foot_touchdown, s.foot_vel_w[:, :, 2] ** 2, 0.0), axis=1)


@term("joint_torque")
def joint_torque(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """|tau|^2, Nm^2."""
    return np.sum(s.torque_nm**2, axis=1)


@term("joint_acceleration")
def joint_acceleration(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """|qddot|^2, (rad/s^2)^2."""
    return np.sum(s.qddot**2, axis=1)


@term("action_rate")
def action_rate(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """|a_t - a_{t-1}|^2."""
    return np.sum((s.action - s.last_action) ** 2, axis=1)


@term("total_power")
def total_power(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """(sum_j max(tau_j qdot_j, 0))^2, W^2: the report's power penalty with no power
    recovery. A braking joint (tau qdot < 0) counts as 0 W rather than cancelling another
    joint's positive work, since the motors do not regenerate."""
    return np.sum(np.maximum(s.torque_nm * s.qdot, 0.0), axis=1) ** 2


@term("lin_vel_progress")
def lin_vel_progress(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """Planar velocity along the command direction over the command speed, clipped to
    [-1, 1]; 0 for commands slower than 0.05 m/s. Not in the report: a Gaussian tracking
    kernel pays a robot that stands still under a slow command (docs/conventions.md, "Tracking width"), this term
    pays nothing for standing and full marks for moving at least as fast as asked."""
    cmd = s.cmd[:, :2]
    speed = np.linalg.norm(cmd, axis=1)
    along = np.sum(s.base_linvel_b[:, :2] * cmd, axis=1) / np.maximum(speed, 1e-9) ** 2
    return np.where(speed > 0.05, np.clip(along, -1.0, 1.0), 0.0)


@term("lin_vel_z")
def lin_vel_z(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """v_z^2 of the base, (m/s)^2. Not in the report; quick uses it against hopping."""
    return s.base_linvel_b[:, 2] ** 2


@term("ang_vel_xy")
def ang_vel_xy(s: StepSnapshot, p: TermParams) -> np.ndarray:
    """|w_xy|^2 of the base (roll and pitch rates), (rad/s)^2. Not in the report."""
    return np.sum(s.base_angvel_b[:, :2] ** 2, axis=1)
