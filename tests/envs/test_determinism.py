"""A seed fixes a run: same seed and actions give identical observations; another differs."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lunarexp.envs import make_env

from .conftest import env_cfg

N = 3


def rollout(contact, seed, steps):
    env = make_env(
        env_cfg(f"contact={contact}", "terrain=perlin_gentle"),
        num_envs=N,
        seed=seed,
        terrain_difficulty=0.5,
    )
    actions = np.random.default_rng(123).normal(0.0, 0.5, size=(steps, N, 12))
    obs = [env.get_observations()["policy"].clone()]
    for a in actions:
        o, r, d, _ = env.step(torch.as_tensor(a, dtype=torch.float32))
        obs.append(torch.cat([o["policy"], o["critic"], r[:, None]], dim=1))
    return obs


@pytest.mark.parametrize("contact, steps", [("rigid", 40), ("soft", 15)])
def test_same_seed_same_actions_give_identical_observations(contact, steps):
    a = rollout(contact, seed=7, steps=steps)
    b = rollout(contact, seed=7, steps=steps)
    for t, (x, y) in enumerate(zip(a, b, strict=True)):
        assert torch.equal(x, y), f"step {t}"


def test_different_seed_gives_different_observations():
    a = rollout("rigid", seed=7, steps=5)
    b = rollout("rigid", seed=8, steps=5)
    # Commands, spawn yaw, friction and terrain all follow the seed.
    assert not torch.equal(a[-1], b[-1])
