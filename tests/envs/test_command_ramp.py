"""The command ramp after a reset (``env.command_ramp_s``): the command in force rises
linearly from zero to the target, alike in training and evaluation, and the evaluation's
commanded distance is that of the command in force."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lunarexp.analysis.metrics import commanded_distance_m
from lunarexp.config import ConfigError, compose
from lunarexp.envs.commands import ramp_factor
from lunarexp.envs.quadruped_env import QuadrupedEnv
from lunarexp.evaluate.traversals import run_scenario

from .conftest import env_cfg

CMD = slice(27, 30)  # the policy's command slot (tests/envs/test_observations.py)
STAND = lambda obs: torch.zeros(obs["policy"].shape[0], 12)  # noqa: E731


def test_ramp_factor_is_linear_to_one_and_one_without_a_ramp():
    assert ramp_factor(np.array([0, 10, 25, 50, 80]), 50).tolist() == [0.0, 0.2, 0.5, 1.0, 1.0]
    assert ramp_factor(np.array([0, 3]), 0).tolist() == [1.0, 1.0]


def test_a_fixed_command_is_ramped_in_over_the_ramp_then_held():
    env = QuadrupedEnv(env_cfg("env.command_ramp_s=0.5"), num_envs=2)  # 25 steps at 50 Hz
    target = np.array([[0.4, 0.0, 0.1], [-0.2, 0.3, 0.0]])
    env.set_commands(target)
    obs = env.reset()[0]["policy"]
    assert np.allclose(obs[:, CMD].numpy(), 0.0)  # at the reset: nothing commanded
    for k in range(1, 31):
        obs = env.step(torch.zeros(2, 12))[0]["policy"]
        expected = target * min(1.0, k / 25)
        assert np.allclose(env.commands, expected), k
        assert np.allclose(obs[:, CMD].numpy(), 0.5 * expected, atol=1e-6)  # obs: half
        assert np.allclose(env.last_snapshot.cmd, expected)  # what the rewards compare with


def test_a_reset_restarts_the_ramp_of_that_env_only():
    env = QuadrupedEnv(env_cfg("env.command_ramp_s=0.5"), num_envs=2)
    env.set_commands(np.array([[0.4, 0.0, 0.0], [0.4, 0.0, 0.0]]))
    env.reset()
    for _ in range(30):
        env.step(torch.zeros(2, 12))
    env.reset_idx(np.array([1]))
    assert np.allclose(env.commands, [[0.4, 0.0, 0.0], [0.0, 0.0, 0.0]])


def test_a_command_drawn_mid_episode_is_in_force_at_once():
    env = QuadrupedEnv(env_cfg("env.command_ramp_s=0.5"), num_envs=3)
    env.reset()
    assert np.allclose(env.commands, 0.0)  # the first draw is ramped in
    env.episode_length_buf[:] = 100
    env.resample_commands(np.arange(3))
    assert np.allclose(env.commands, env.command.target)
    assert np.abs(env.commands).sum() > 0


def test_without_a_ramp_the_command_is_the_target_from_the_reset():
    env = QuadrupedEnv(env_cfg(), num_envs=2)
    env.reset()
    assert np.allclose(env.commands, env.command.target) and np.abs(env.commands).sum() > 0


def test_the_evaluation_records_and_measures_against_the_ramped_command():
    cfg = compose(
        ["runtime.sim_threads=1", "scale.eval_duration_scale=0.02", "env.command_ramp_s=0.5"]
    )
    scenario = cfg.eval.scenarios[0]  # slow: 0.2 m/s for 50 s x 0.02 = 1 s = 50 steps
    tr = run_scenario(cfg, STAND, scenario, n=2, seed=5)
    speed = np.linalg.norm(tr.commands[:, :2], axis=1)
    # Step k (1-based) commands min(1, k / 25) of the target: sum over 50 steps of
    # 0.02 s x v x factor = 0.02 v (sum_{k=1}^{25} k / 25 + 25) = 0.02 v (13 + 25) = 0.76 v.
    assert np.allclose(commanded_distance_m(tr.cmd_xy, tr.dt_s), 0.76 * speed)
    assert np.allclose(np.linalg.norm(tr.cmd_xy[:, -1], axis=1), speed)


@pytest.mark.parametrize("value", ["-0.1", "20.0"])
def test_a_negative_ramp_or_one_as_long_as_the_episode_is_refused(value):
    with pytest.raises(ConfigError, match="env.command_ramp_s"):
        compose([f"env.command_ramp_s={value}"])
