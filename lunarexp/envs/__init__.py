"""Batched MuJoCo environments (rsl-rl VecEnv)."""

from __future__ import annotations


def make_env(cfg, **kwargs):
    """The rsl-rl VecEnv for a composed config; ``env.model`` is its MjModel.

    kwargs go to QuadrupedEnv (num_envs, seed, terrain_difficulty, device)."""
    from lunarexp.envs.quadruped_env import QuadrupedEnv

    return QuadrupedEnv(cfg, **kwargs)
