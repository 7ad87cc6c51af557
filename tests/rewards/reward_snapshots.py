"""Hand-made reward snapshots for the reward tests."""

from __future__ import annotations

import numpy as np

from lunarexp.rewards import StepSnapshot

N = 2


def snapshot(**fields) -> StepSnapshot:
    """A level, motionless, contact-free step of N envs, with ``fields`` overridden."""
    base = dict(
        cmd=np.zeros((N, 3)),
        base_linvel_b=np.zeros((N, 3)),
        base_angvel_b=np.zeros((N, 3)),
        projected_gravity_b=np.tile([0.0, 0.0, -1.0], (N, 1)),
        q=np.zeros((N, 12)),
        qdot=np.zeros((N, 12)),
        qddot=np.zeros((N, 12)),
        torque_nm=np.zeros((N, 12)),
        action=np.zeros((N, 12)),
        last_action=np.zeros((N, 12)),
        q_min=np.full(12, -1.0),
        q_max=np.full(12, 1.0),
        undesired_contacts=np.zeros(N, dtype=np.int64),
        foot_touchdown=np.zeros((N, 4), bool),
        foot_vel_w=np.zeros((N, 4, 3)),
        foot_air_time_s=np.zeros((N, 4)),
    )
    base.update(fields)
    return StepSnapshot(**base)
