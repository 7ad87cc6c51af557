"""Measuring at the physics rate on rigid ground in one MuJoCo call per control step
(``QuadrupedEnv.advance_measured``): the same states and readings as a substep loop."""

from __future__ import annotations

import numpy as np
import torch

from lunarexp.contact.model import ContactStep
from lunarexp.envs import make_env

from .conftest import env_cfg


def substep_loop(view, substeps: int, measure: bool) -> ContactStep:
    """The reference: one ``Batch.step`` per substep, the touch sensors read after each."""
    touch_sum = np.zeros((view.num_envs, 4))
    for _ in range(substeps):
        view.substep()
        touch_sum += view.foot_touch_n()
    return ContactStep(touch_sum / substeps, None, np.zeros((view.num_envs, 4), bool))


def test_one_call_measured_step_reads_what_a_substep_loop_reads():
    # Random actions on the evaluation's rough terrain: feet slip, lift and land.
    cfg = env_cfg("contact=rigid", "terrain=perlin_gentle")
    one_call, looped = (make_env(cfg, num_envs=3, seed=4, terrain_difficulty=0.3) for _ in range(2))
    looped.contact.step = substep_loop  # an instance attribute: called as (view, ...)
    for env in (one_call, looped):
        env.measure_physics_rate = env.record_steps = True
    rng = np.random.default_rng(1)
    for _ in range(40):
        action = torch.as_tensor(rng.normal(0.0, 0.5, (3, 12)), dtype=torch.float32)
        out = [env.step(action)[3]["step"] for env in (one_call, looped)]
        np.testing.assert_array_equal(one_call.qpos, looped.qpos)
        np.testing.assert_array_equal(out[0].foot_normal_force_n, out[1].foot_normal_force_n)
        for key, value in out[0].joint_means.items():
            np.testing.assert_array_equal(value, out[1].joint_means[key], err_msg=key)
    assert (out[0].foot_normal_force_n > 0).any(), "some foot stands on the ground"


def test_a_mujoco_warning_while_measuring_ends_that_episode_as_diverged():
    # A control of 0.25e12 is beyond MuJoCo's 1e10 limit: it warns (bad control) and, in
    # the one-call step, stops that simulation for the rest of the step; its state is not
    # the loop's any more, so the episode ends as a divergence. The other env walks on.
    env = make_env(env_cfg("contact=rigid", "terrain=flat"), num_envs=2, seed=0)
    env.measure_physics_rate = True
    for _ in range(5):
        env.step(torch.zeros(2, 12))
    action = torch.zeros(2, 12)
    action[0, 3] = 1e12
    _, _, done, extras = env.step(action)
    assert extras["diverged"].tolist() == [True, False]
    assert done.tolist() == [1, 0]
