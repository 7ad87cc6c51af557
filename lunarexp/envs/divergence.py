"""When a simulation of the batch has diverged: its state is no longer physical, so its
episode is reset without blaming the policy (the env's docstring, "Divergence").

A simulation has diverged when its state is not finite, MuJoCo reports an error status or
one of :data:`INSTABILITY_WARNINGS` since the last check, or its base or a joint moves
faster than the config's limits (``env.max_base_speed_m_s``, ``env.max_joint_speed_rad_s``).
"""

from __future__ import annotations

import mujoco
import numpy as np

#: MuJoCo warnings after which mj_step has silently reset the simulation to the model's
#: defaults (bad qpos/qvel/qacc): divergences, though the state they leave is finite.
INSTABILITY_WARNINGS = [
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQACC),
]


def warning_counts(batch, kinds: list[int] | None = None) -> np.ndarray:
    """(N,) running count of MuJoCo warnings of ``kinds`` (None: every kind) per simulation
    of a ``mujoco.batch.Batch`` (reset with its data)."""
    counts = np.asarray(batch.warning)[:, :, 1]
    return (counts if kinds is None else counts[:, kinds]).sum(axis=1)


def unphysical(
    qpos: np.ndarray, qvel: np.ndarray, status, base_linvel_w: np.ndarray, qdot: np.ndarray, env_cfg
) -> np.ndarray:
    """(N,) simulations whose state is not finite, whose MuJoCo status is an error, or whose
    base (m/s) or fastest joint (rad/s) exceeds ``env_cfg``'s speed limits."""
    bad = ~(np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1))
    bad |= np.asarray(status) != 0
    with np.errstate(invalid="ignore"):
        bad |= np.linalg.norm(base_linvel_w, axis=1) > env_cfg.max_base_speed_m_s
        bad |= np.abs(qdot).max(axis=1) > env_cfg.max_joint_speed_rad_s
    return bad
