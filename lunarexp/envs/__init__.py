"""Batched MuJoCo environments (rsl-rl VecEnv)."""

from __future__ import annotations

from omegaconf import OmegaConf

from lunarexp.config.schema_world import training_physics_hz
from lunarexp.envs.quadruped_env import QuadrupedEnv


def make_env(cfg, **kwargs):
    """The rsl-rl VecEnv for a composed config, at the evaluation rate
    ``contact.physics_hz``; ``env.model`` is its MjModel.

    kwargs go to QuadrupedEnv (num_envs, seed, terrain_difficulty, device)."""
    return QuadrupedEnv(cfg, **kwargs)


def make_training_env(cfg, **kwargs):
    """:func:`make_env` at the training rate (``physics.train_rate_fraction`` x
    ``contact.physics_hz``): the env's config says the rate it runs at, the run's config
    keeps the evaluation rate."""
    hz = training_physics_hz(cfg)
    if hz != float(cfg.contact.physics_hz):
        cfg = OmegaConf.merge(cfg, {"contact": {"physics_hz": hz}})
    return QuadrupedEnv(cfg, **kwargs)
