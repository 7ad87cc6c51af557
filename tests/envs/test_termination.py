"""Undesired contact is judged against the surface the robot stands on, by one rule for both
contact models: the signed distance of the base, thigh and shank geoms to the terrain (rigid)
or to the soil surface (soft)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import torch

from lunarexp.envs import make_env
from lunarexp.envs.termination import surface_gaps_m, surface_probes

from .conftest import env_cfg

BOX, CAPSULE = int(mujoco.mjtGeom.mjGEOM_BOX), int(mujoco.mjtGeom.mjGEOM_CAPSULE)


def rot_x(angle_rad):
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def plane(slope):
    """Ground z = slope x: height and unit normal (-slope, 0, 1) / sqrt(1 + slope^2)."""

    def ground_under(xy):
        normal = np.zeros(xy.shape[:-1] + (3,))
        normal[..., 0], normal[..., 2] = -slope, 1.0
        return slope * xy[..., 0], normal / math.hypot(1.0, slope)

    return ground_under


def gaps(types, sizes, pos, mats, ground_under, soil_offset_m=0.0):
    probes = surface_probes(np.array(types), np.array(sizes, float))
    xmat = np.stack([m.ravel() for m in mats])[None]
    return surface_gaps_m(probes, np.array(pos, float)[None], xmat, ground_under, soil_offset_m)[0]


def test_gaps_of_a_tilted_box_and_of_capsules_over_flat_ground_are_their_lowest_points():
    # Box of half sizes (0.15, 0.15, 0.05) rolled 30 deg, centre 0.2 m up: its lowest corner
    # is 0.15 sin 30 + 0.05 cos 30 = 0.1183 m below the centre. Capsules of radius 0.012 and
    # half length 0.1 at 0.05 m: lying flat, 0.05 - 0.012 = 0.038; standing, 0.05 - 0.112.
    g = gaps(
        [BOX, CAPSULE, CAPSULE],
        [[0.15, 0.15, 0.05], [0.012, 0.1, 0], [0.012, 0.1, 0]],
        [[0, 0, 0.2], [1, 0, 0.05], [2, 0, 0.05]],
        [rot_x(math.radians(30)), rot_x(math.pi / 2), np.eye(3)],
        plane(0.0),
    )
    np.testing.assert_allclose(
        g, [0.2 - 0.075 - 0.05 * math.cos(math.radians(30)), 0.038, -0.062], atol=1e-12
    )


def test_gap_is_the_normal_distance_to_the_sloped_surface_less_the_soil_offset():
    # Ground z = 0.3 x; a point (x0, 0, z0) is (z0 - 0.3 x0) / sqrt(1.09) from it. A level
    # capsule (axis along y after rolling 90 deg about x) at x0 = 1, z0 = 0.5: its segment
    # lies along y at constant height, so its distance is (0.5 - 0.3) / sqrt(1.09) - radius,
    # and a 0.05 m soil layer on that ground brings its surface 0.05 m closer along the normal.
    rolled = rot_x(math.pi / 2)
    rigid = gaps([CAPSULE], [[0.012, 0.1, 0]], [[1.0, 0.0, 0.5]], [rolled], plane(0.3))
    soft = gaps([CAPSULE], [[0.012, 0.1, 0]], [[1.0, 0.0, 0.5]], [rolled], plane(0.3), 0.05)
    expected = 0.2 / math.sqrt(1.09) - 0.012
    np.testing.assert_allclose(rigid, [expected], atol=1e-12)
    np.testing.assert_allclose(soft, [expected - 0.05], atol=1e-12)


DROP_M = 0.10  # base bottom above its surface at release
RAISED_Q = np.array([0.0, 1.2, -0.4])  # thigh 1.2 rad, shank 0.8 rad above horizontal


def dropped_env(contact):
    """One robot released level, legs raised above the base, its base box DROP_M above the
    surface it stands on; and the action that holds the legs raised."""
    env = make_env(env_cfg(f"contact={contact}", "terrain=flat"), num_envs=1, seed=0)
    env.max_episode_length = 10**6
    env.set_start_poses(np.zeros((1, 2)), np.zeros(1))
    env.reset()
    q = np.tile(RAISED_Q, 4)
    half_z = 0.5 * float(env.cfg.robot.base_size_m[2])
    env.qpos[0, 2] = env.soil_offset_m + half_z + DROP_M
    env.qpos[0, env.info.qpos_joints] = q
    env.ctrl[0] = q
    env.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
    action = torch.as_tensor(
        (q - env.info.default_q) / float(env.cfg.env.action_scale), dtype=torch.float32
    )[None]
    return env, action


def termination_step(contact, steps=30):
    """The control step (1-based) at which the dropped robot's episode terminates."""
    env, action = dropped_env(contact)
    for t in range(1, steps + 1):
        _, _, done, extras = env.step(action)
        if bool(done[0]):
            assert not bool(extras["time_outs"][0])
            return t
    return None


def test_a_base_dropped_on_rigid_ground_and_on_soil_terminates_at_the_same_step():
    # Free fall in lunar gravity: the base bottom reaches its surface after
    # sqrt(2 x 0.10 / 1.62) = 0.351 s, inside control step 18 (0.34 .. 0.36 s). Until then the
    # two models are the same free fall (raised feet meet neither soil nor ground); at the end
    # of step 18 the soft base is 5 mm into the soil, and the rigid base is held near the
    # surface by a contact begun 8.6 ms before, less than MuJoCo's 20 ms contact time
    # constant, so still penetrating: both terminate at step 18. One step of slack covers a
    # rigid contact that already pushed the box back out by the step's end.
    expected = math.ceil(math.sqrt(2 * DROP_M / 1.62) / 0.02)
    assert expected == 18
    assert termination_step("soft") == expected
    assert abs(termination_step("rigid") - expected) <= 1


def test_on_rigid_ground_the_rule_fires_with_mujocos_contacts():
    # The rule and MuJoCo's own contacts (touch sensors on the same bodies) agree step by
    # step through the drop and the impact, stepping the physics without the env's reset.
    env, action = dropped_env("rigid")
    env.ctrl[:] = env.cfg.env.action_scale * action.numpy() + env.info.default_q
    rule, mujoco_touch = [], []
    for _ in range(25):
        env._physics_step()
        rule.append(bool((env.undesired_gaps_m() <= 0.0).any()))
        mujoco_touch.append(bool((env.sensordata[:, env.info.sensor_undesired_touch] > 0).any()))
    assert rule == mujoco_touch
    assert rule.index(True) == 17  # step 18, as derived above
