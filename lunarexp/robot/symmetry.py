"""Mirror symmetries of the arachnid quadruped, for symmetric policies (rsl-rl's symmetry
augmentation and mirror loss).

The legs sit at 45 (fl), 135 (rl), 225 (rr) and 315 (fr) degrees about the base z axis,
each with a hip yaw joint about z and pitch and knee joints about the leg's tangential
axis, so the robot is symmetric under the two reflections of the base frame:

- ``left_right``: y -> -y, M = diag(1, -1, 1); legs fl <-> fr, rl <-> rr;
- ``front_back``: x -> -x, M = diag(-1, 1, 1); legs fl <-> rl, fr <-> rr.

Under a reflection M (det M = -1), a vector v (linear velocity, gravity) maps to M v and
a pseudovector w (angular velocity, yaw rate) to det(M) M w = -M w. A rotation about an
axis in the mirror plane reverses its sense, so every hip yaw angle changes sign; the
pitch and knee axes of a leg map onto minus the axes of its mirror leg, which leaves
their angles unchanged (R(a, q) -> R(M a, -q) = R(-a', -q) = R(a', q)). Joint angles are
absolute (the default yaw is 0 and the yaw range symmetric, so the mirror of a feasible
posture is feasible). Commands are (vx, vy, yaw rate) in the base frame.

The observation layouts are those of :mod:`lunarexp.envs.quadruped_env`: ``policy`` =
7 past base angular velocities, (with ``env.policy_sees_base_linvel``) linear velocity,
angular velocity, projected gravity, 0.5 x command, q, qdot, last action; ``critic`` =
linear velocity followed by the same terms without the history. Everything here is a
pure function of batched tensors (last axis = features).
"""

from __future__ import annotations

import torch
from tensordict import TensorDict

from lunarexp.config.schema_learning import Mirror
from lunarexp.robot.model import LEGS

MIRRORS: dict[str, tuple[float, float, float]] = {
    Mirror.left_right.value: (1.0, -1.0, 1.0),
    Mirror.front_back.value: (-1.0, 1.0, 1.0),
}
"""The diagonal of each reflection of the base frame."""

_LEG_MIRROR = {
    "left_right": {"fl": "fr", "rl": "rr", "rr": "rl", "fr": "fl"},
    "front_back": {"fl": "rl", "rl": "fl", "rr": "fr", "fr": "rr"},
}
_JOINT_SIGN = (-1.0, 1.0, 1.0)  # yaw, pitch, knee
HISTORY = 7
"""Past angular velocities in the policy observation (as the env)."""


def joint_permutation(mirror: str) -> tuple[list[int], list[float]]:
    """(source index, sign) per joint: mirrored[..., j] = sign[j] x x[..., source[j]]."""
    source, sign = [], []
    for leg in LEGS:
        other = LEGS.index(_LEG_MIRROR[mirror][leg])
        for k in range(3):
            source.append(3 * other + k)
            sign.append(_JOINT_SIGN[k])
    return source, sign


def mirror_joints(x: torch.Tensor, mirror: str) -> torch.Tensor:
    """(..., 12) joint angles, speeds or actions (legs fl, rl, rr, fr; yaw, pitch, knee)."""
    source, sign = joint_permutation(mirror)
    return x[..., source] * x.new_tensor(sign)


def mirror_vector(v: torch.Tensor, mirror: str) -> torch.Tensor:
    """(..., 3) polar vectors: M v."""
    return v * v.new_tensor(MIRRORS[mirror])


def mirror_pseudovector(w: torch.Tensor, mirror: str) -> torch.Tensor:
    """(..., 3) pseudovectors (angular velocities): -M w."""
    return -w * w.new_tensor(MIRRORS[mirror])


def mirror_command(c: torch.Tensor, mirror: str) -> torch.Tensor:
    """(..., 3) base-frame commands (vx, vy, yaw rate): planar velocity as a vector, yaw
    rate as the z part of a pseudovector."""
    m = MIRRORS[mirror]
    return c * c.new_tensor([m[0], m[1], -m[2]])


def _shared(x: torch.Tensor, mirror: str) -> list[torch.Tensor]:
    """The terms common to both observations: angvel, gravity, command, q, qdot, action."""
    return [
        mirror_pseudovector(x[..., 0:3], mirror),
        mirror_vector(x[..., 3:6], mirror),
        mirror_command(x[..., 6:9], mirror),
        mirror_joints(x[..., 9:21], mirror),
        mirror_joints(x[..., 21:33], mirror),
        mirror_joints(x[..., 33:45], mirror),
    ]


POLICY_OBS_WIDTHS = {66: False, 69: True}
"""Width of the ``policy`` observation -> whether it holds the base linear velocity
(``env.policy_sees_base_linvel``); the gait clock's 2 values are never mirrored here."""


def mirror_policy_obs(obs: torch.Tensor, mirror: str) -> torch.Tensor:
    """(..., 66) ``policy`` observations, or (..., 69) with the base linear velocity after
    the history."""
    if obs.shape[-1] not in POLICY_OBS_WIDTHS:
        raise ValueError(
            f"policy observations of width {obs.shape[-1]}: the mirrors know "
            f"widths {sorted(POLICY_OBS_WIDTHS)}"
        )
    h = 3 * HISTORY
    hist = obs[..., :h].reshape(*obs.shape[:-1], HISTORY, 3)
    parts = [mirror_pseudovector(hist, mirror).reshape(*obs.shape[:-1], h)]
    if POLICY_OBS_WIDTHS[obs.shape[-1]]:
        parts.append(mirror_vector(obs[..., h : h + 3], mirror))
        h += 3
    return torch.cat([*parts, *_shared(obs[..., h:], mirror)], dim=-1)


def mirror_critic_obs(obs: torch.Tensor, mirror: str) -> torch.Tensor:
    """(..., 48) ``critic`` observations."""
    return torch.cat([mirror_vector(obs[..., 0:3], mirror), *_shared(obs[..., 3:], mirror)], dim=-1)


def mirror_group(mirrors: tuple[str, ...]) -> list[tuple[str, ...]]:
    """The transformations that ``mirrors`` generate, identity first, each as the sequence
    of reflections to apply: one mirror gives 2, both give 4 (with the 180 degree turn)."""
    group: list[tuple[str, ...]] = [()]
    for m in mirrors:
        group += [g + (m,) for g in group]
    return group


def _apply(fn, x: torch.Tensor, transform: tuple[str, ...]) -> torch.Tensor:
    for m in transform:
        x = fn(x, m)
    return x


def augmentation(mirrors: tuple[str, ...]):
    """rsl-rl's ``data_augmentation_func(env, obs, actions)`` for the group of ``mirrors``:
    the batch followed by each of its mirror images (batch size x group size)."""
    group = mirror_group(tuple(mirrors))

    def augment(env=None, obs: TensorDict | None = None, actions: torch.Tensor | None = None):
        obs_out = None
        if obs is not None:
            parts = {"policy": mirror_policy_obs, "critic": mirror_critic_obs}
            obs_out = TensorDict(
                {
                    key: torch.cat([_apply(parts[key], obs[key], g) for g in group])
                    # Iterating a TensorDict yields rows, hence .keys().
                    for key in obs.keys()  # noqa: SIM118
                },
                batch_size=[obs.batch_size[0] * len(group)],
            )
        act_out = None
        if actions is not None:
            act_out = torch.cat([_apply(mirror_joints, actions, g) for g in group])
        return obs_out, act_out

    return augment
