"""The env's per-foot air time: the length of the swing a touchdown ends."""

from __future__ import annotations

import numpy as np
import torch

from lunarexp.config import compose
from lunarexp.envs import make_env


def test_air_time_at_touchdown_counts_the_steps_of_the_swing():
    env = make_env(compose(["scale=smoke", "terrain=flat"]), num_envs=1, seed=0)
    dt = env.control_dt
    threshold = float(env.cfg.contact.contact_force_threshold_n)
    # Script the contact signal through the measured force: 1 step on the ground, 3 steps
    # in the air, touchdown at the 5th step -> swing of 4 control steps (the touchdown step
    # included), then 0 again while standing.
    forces = [1.0, 0.0, 0.0, 0.0, 1.0, 1.0]
    seen = []
    step = env._physics_step

    def scripted():
        step()
        env.foot_normal_force_n[:] = forces[len(seen)] * 10 * threshold

    env._physics_step = scripted
    for _ in forces:
        env.step(torch.zeros(1, 12))
        seen.append(
            (env.last_snapshot.foot_touchdown[0, 0], env.last_snapshot.foot_air_time_s[0, 0])
        )
    touchdowns = [t for t, _ in seen]
    assert touchdowns == [False, False, False, False, True, False]
    np.testing.assert_allclose([a for _, a in seen], [0, dt, 2 * dt, 3 * dt, 4 * dt, 0], atol=1e-12)
