"""The env's terrain query agrees with MuJoCo's own heightfield (rays on env.model and on
the Batch's per-simulation copies), before and after a curriculum update of the difficulty."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from lunarexp.envs import make_env

from .conftest import env_cfg


@pytest.fixture(scope="module")
def env():
    return make_env(env_cfg("terrain=perlin_gentle"), num_envs=2, seed=0, terrain_difficulty=0.6)


def _points(n=300, seed=1):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-11.5, 11.5, size=(n, 2))
    return xy


def _ray_heights_on_model(model, xy):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    ground = model.geom("terrain").id
    robot_root = model.body("base").id
    z_top = 5.0
    heights, normals = [], []
    for x, y in xy:
        geomid = np.array([-1], dtype=np.int32)
        normal = np.zeros(3)
        # Exclude nothing but the robot's bodies by only accepting hits on the terrain geom.
        dist = mujoco.mj_ray(
            model,
            data,
            np.array([x, y, z_top]),
            np.array([0.0, 0.0, -1.0]),
            None,
            True,
            robot_root,
            geomid,
            normal,
        )
        heights.append(z_top - dist if geomid[0] == ground else np.nan)
        normals.append(normal)
    return np.array(heights), np.array(normals)


def test_ground_under_matches_mj_ray_on_the_env_model(env):
    xy = _points()
    z, n = env.ground_under(xy)
    ray_z, ray_n = _ray_heights_on_model(env.model, xy)
    hit = np.isfinite(ray_z)
    assert hit.mean() > 0.95
    assert np.ptp(z) > 0.05  # the field is not flat at difficulty 0.6 (0.18 m peak to peak)
    # hfield data are float32: ~1e-7 relative rounding of heights of ~0.2 m.
    np.testing.assert_allclose(z[hit], ray_z[hit], atol=1e-5)
    np.testing.assert_allclose(n[hit], ray_n[hit], atol=1e-4)


def test_ground_under_matches_the_batch_after_a_difficulty_update(env):
    env.set_terrain_difficulty(0.9)
    xy = _points(seed=2)
    z, _ = env.ground_under(xy)
    ray_z, _ = _ray_heights_on_model(env.model, xy)
    hit = np.isfinite(ray_z)
    np.testing.assert_allclose(z[hit], ray_z[hit], atol=1e-5)
    # The Batch's own models were rebuilt with the new heights too.
    pnt = np.column_stack([xy, np.full(len(xy), 5.0)])
    dist, geomid = env.batch.ray(pnt, np.array([0.0, 0.0, -1.0]))
    ground = env.model.geom("terrain").id
    for sim in range(env.num_envs):
        ok = geomid[sim] == ground
        assert ok.mean() > 0.95
        np.testing.assert_allclose(5.0 - dist[sim][ok], z[ok], atol=1e-5)
