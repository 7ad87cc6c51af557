"""Past the Perlin field's border both contact models meet the same ground: flat at z = 0,
MuJoCo's edge ring for the rigid contact and the height query (soil surface 5 cm above it)
for the RFT contact, so a training episode that walks off the field goes on alike."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from lunarexp.envs import make_env

from .conftest import env_cfg

# Beyond the 24 m field (border at +-12 m), inside the 50 m ring: past each side and corner.
PAST_XY = np.array([[12.4, 0.0], [-20.0, 3.0], [5.0, 30.0], [-1.0, -45.0], [40.0, 40.0]])


def test_past_the_border_mujoco_and_the_height_query_both_give_flat_ground_at_zero():
    env = make_env(
        env_cfg("contact=rigid", "terrain=perlin_gentle"),
        num_envs=1,
        seed=0,
        terrain_difficulty=0.75,
    )
    data = mujoco.MjData(env.model)
    mujoco.mj_forward(env.model, data)
    geom = np.zeros(1, np.int32)
    for x, y in PAST_XY:
        normal = np.zeros(3)
        dist = mujoco.mj_ray(
            env.model,
            data,
            np.array([x, y, 5.0]),
            np.array([0.0, 0.0, -1.0]),
            None,
            1,
            env.model.body("base").id,
            geom,
            normal,
        )
        assert geom[0] in env.info.ground_geoms  # a ground geom is there (none used to be)
        assert 5.0 - dist == pytest.approx(0.0, abs=1e-9)
        np.testing.assert_allclose(normal, [0.0, 0.0, 1.0], atol=1e-12)
    z, normal = env.ground_under(PAST_XY)
    np.testing.assert_array_equal(z, 0.0)
    np.testing.assert_array_equal(normal, [[0.0, 0.0, 1.0]] * len(PAST_XY))
    # The field reaches the ring at its height: its border vertices are all 0.
    h = env.terrain.heights_m(0.75)
    assert h.max() > 0.1
    for edge in (h[0], h[-1], h[:, 0], h[:, -1]):
        np.testing.assert_array_equal(edge, 0.0)


def stand(contact, terrain, start_xy, yaw, steps=75):
    """Base heights after standing ``steps`` control steps (zero actions) at the start poses;
    fails if any episode ends."""
    env = make_env(
        env_cfg(f"contact={contact}", f"terrain={terrain}"),
        num_envs=len(yaw),
        seed=0,
        terrain_difficulty=0.75,
    )
    env.set_start_poses(start_xy, yaw)
    env.reset()
    for _ in range(steps):
        _, _, done, _ = env.step(torch.zeros(len(yaw), 12))
        assert not done.any()
    return env.base_pos_w[:, 2].copy()


@pytest.mark.parametrize("contact", ["rigid", "soft"])
def test_a_robot_past_the_border_stands_as_on_the_flat_terrain(contact):
    # One robot straddling the border, one well past it: for 1.5 s neither falls, and each
    # stands exactly as the same robot does on the flat terrain (ground z = 0 everywhere,
    # soil on top of it in soft), to 1 mm: past the border the ground is that ground.
    yaw = np.array([0.3, -2.0])
    past = stand(contact, "perlin_gentle", np.array([[12.0, 2.0], [-25.0, 18.0]]), yaw)
    flat = stand(contact, "flat", np.zeros((2, 2)), yaw)
    np.testing.assert_allclose(past, flat, atol=1e-3)
