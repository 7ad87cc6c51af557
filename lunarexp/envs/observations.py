"""The policy's and the critic's observations of one control step (the report's table).

``policy`` (66) = 7 past base angular velocities (oldest first, 21), base angular velocity
(3), projected gravity (3), 0.5 x command (3), q (12), qdot (12), last action (12);
``critic`` (48) = base linear velocity (3) followed by every shared term except the
angular-velocity history. With ``env.policy_sees_base_linvel`` the policy gets the base
linear velocity too, after the history. Velocities are in the base frame. The gait clock,
when on, ends both (its sin / cos terms).
"""

from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

HISTORY = 7
"""Past base angular velocities the policy sees."""
NUM_ACTIONS = 12
POLICY_OBS_DIM = 3 * HISTORY + 3 + 3 + 3 + 3 * NUM_ACTIONS
"""Width of the ``policy`` observation without the options (module docstring)."""
COMMAND_SCALE = 0.5
"""The command enters both observations scaled by this (the report's)."""


def observations(
    *,
    angvel_hist: np.ndarray,
    base_angvel_b: np.ndarray,
    projected_gravity_b: np.ndarray,
    command: np.ndarray,
    q: np.ndarray,
    qdot: np.ndarray,
    action: np.ndarray,
    base_linvel_b: np.ndarray,
    clock: list[np.ndarray],
    policy_sees_base_linvel: bool,
) -> TensorDict:
    """The (N, ...) observations as float32 tensors. ``angvel_hist`` (N, HISTORY, 3),
    oldest first; ``command`` (N, 3) vx, vy (m/s), yaw rate (rad/s); ``clock`` the gait
    clock's (N, k) terms (empty without it); the rest (N, 3) or (N, 12)."""
    n = len(q)
    shared = [base_angvel_b, projected_gravity_b, COMMAND_SCALE * command, q, qdot, action]
    shared += clock
    linvel = [base_linvel_b] if policy_sees_base_linvel else []
    policy = np.concatenate([angvel_hist.reshape(n, -1), *linvel, *shared], axis=1)
    critic = np.concatenate([base_linvel_b, *shared], axis=1)
    return TensorDict(
        {
            "policy": torch.as_tensor(policy, dtype=torch.float32),
            "critic": torch.as_tensor(critic, dtype=torch.float32),
        },
        batch_size=[n],
    )
