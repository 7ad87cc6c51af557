"""NaN smoke test under large random actions, and recovery from an injected NaN state."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lunarexp.envs import make_env

from .conftest import env_cfg

N = 4


@pytest.mark.parametrize("contact, steps", [("rigid", 300), ("soft", 200)])
def test_large_random_actions_keep_observations_finite(contact, steps):
    env = make_env(
        env_cfg(f"contact={contact}", "terrain=perlin_gentle"),
        num_envs=N,
        seed=0,
        terrain_difficulty=0.5,
    )
    rng = np.random.default_rng(0)
    for _ in range(steps):
        a = torch.as_tensor(rng.normal(0.0, 5.0, size=(N, 12)), dtype=torch.float32)
        obs, rew, done, extras = env.step(a)
        assert torch.isfinite(obs["policy"]).all() and torch.isfinite(obs["critic"]).all()
        assert torch.isfinite(rew).all()
        assert all(np.isfinite(v) for v in extras["log"].values())


@pytest.mark.parametrize("contact", ["rigid", "soft"])
def test_injected_nan_state_resets_that_env_only_and_is_counted(contact):
    cfg = env_cfg(f"contact={contact}", "terrain=flat")
    env = make_env(cfg, num_envs=3, seed=0)
    twin = make_env(cfg, num_envs=3, seed=0)  # the same run without the injection
    zero = torch.zeros(3, 12)
    for _ in range(5):
        for e in (env, twin):
            _, _, done, _ = e.step(zero)
            assert not done.any()
    env.qvel[1, :] = np.nan
    obs, rew, done, extras = env.step(zero)
    twin.step(zero)
    assert done.tolist() == [0, 1, 0]
    assert extras["log"]["/divergence/resets"] == 1.0
    assert env.divergence_resets == 1
    assert extras["time_outs"].tolist() == [False, True, False]  # bootstrapped, not blamed
    assert rew[1].item() == 0.0
    assert torch.isfinite(obs["policy"]).all() and torch.isfinite(obs["critic"]).all()
    assert env.episode_length_buf.tolist() == [6, 0, 6]
    for _ in range(5):
        obs, _, done, _ = env.step(zero)
        twin.step(zero)
        assert not done.any()
        assert torch.isfinite(obs["policy"]).all()
    assert env.episode_length_buf.tolist() == [11, 5, 11]
    assert env.divergence_resets == 1
    # The other envs carried on exactly as in the run without the injection.
    np.testing.assert_array_equal(env.qpos[[0, 2]], twin.qpos[[0, 2]])
    np.testing.assert_array_equal(env.qvel[[0, 2]], twin.qvel[[0, 2]])
