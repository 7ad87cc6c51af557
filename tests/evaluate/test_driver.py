"""The one traversal driver: step records hold the state before the automatic reset,
and evaluation, replay and viewer share the set-up."""

from __future__ import annotations

import numpy as np
import torch

from lunarexp.config import compose
from lunarexp.evaluate.driver import drive, prepare_env, setup_scenario


def test_a_step_record_keeps_the_fallen_state_the_reset_overwrites():
    cfg = compose(["scale=smoke", "runtime.sim_threads=1", "eval.terrain_difficulty=0"])
    sc = setup_scenario(cfg, cfg.eval.scenarios[0], 2, seed=3)
    env = sc.env
    # Push env 0's base into the ground: the step terminates it and resets it to its start.
    env.qpos[0, 2] = 0.05
    rec = next(drive(env, lambda obs: torch.zeros(2, 12), sc.obs, steps=1))
    assert rec.terminated.tolist() == [True, False]
    assert rec.base_pos_w[0, 2] < 0.1 < env.base_pos_w[0, 2]  # record: fallen; env: respawned
    np.testing.assert_array_equal(rec.qpos[0, :3], rec.base_pos_w[0])
    np.testing.assert_allclose(env.base_pos_w[0, :2], env.start_xy_m[0], atol=1e-12)


def test_drive_runs_the_requested_steps_and_before_step_can_change_commands():
    cfg = compose(["scale=smoke", "runtime.sim_threads=1"])
    env = prepare_env(cfg, 1, seed=0, max_steps=None)
    obs, _ = env.reset()
    seen = []

    def before(t, obs):
        env.set_commands(np.array([[0.1 * t, 0.0, 0.0]]))
        return env.get_observations()

    for rec in drive(env, lambda o: torch.zeros(1, 12), obs, steps=3, before_step=before):
        seen.append(rec.snapshot.cmd[0, 0])
    np.testing.assert_allclose(seen, [0.0, 0.1, 0.2])
    assert env.max_episode_length > 10**8 and env.rewards.curriculum_factor == 1.0
