"""Per-environment friction: the report's ranges and the static/dynamic mapping
(lunarexp.contact.rigid), and the coefficient MuJoCo's contacts actually use."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from lunarexp.contact.rigid import friction_per_env
from lunarexp.envs import make_env

from .conftest import env_cfg


def report_friction(mapping):
    # Report: mu_s ~ U[0.3, 1.0]; mu_d = max(f mu_s, 0.1), f ~ U[0.3, 1.1].
    return OmegaConf.create(
        dict(
            static_range=[0.3, 1.0],
            dynamic_factor_range=[0.3, 1.1],
            dynamic_min=0.1,
            mapping=mapping,
        )
    )


def test_mappings_share_the_draws_and_follow_the_reports_formulas():
    n = 20000
    mu_s = friction_per_env(report_friction("static"), n, np.random.default_rng(0))
    mu_d = friction_per_env(report_friction("dynamic"), n, np.random.default_rng(0))
    mean = friction_per_env(report_friction("mean"), n, np.random.default_rng(0))
    assert mu_s.min() >= 0.3 and mu_s.max() <= 1.0
    assert mu_d.min() >= 0.1 and mu_d.max() <= 1.1
    ratio = mu_d / mu_s
    floored = np.isclose(mu_d, 0.1)
    assert ((ratio[~floored] >= 0.3 - 1e-12) & (ratio[~floored] <= 1.1 + 1e-12)).all()
    np.testing.assert_allclose(mean, 0.5 * (mu_s + mu_d), rtol=1e-12)
    # E[mu_s] = 0.65; E[f mu_s] = 0.7 x 0.65 = 0.455 (independent draws; the 0.1 floor only
    # touches f mu_s in [0.09, 0.1], a negligible corner). Standard errors ~0.002.
    assert mu_s.mean() == pytest.approx(0.65, abs=0.01)
    assert mu_d.mean() == pytest.approx(0.455, abs=0.01)


def test_rigid_env_feet_use_their_sampled_friction_in_contact():
    env = make_env(env_cfg("contact=rigid", "terrain=flat"), num_envs=16, seed=0)
    assert (env.friction >= 0.1).all() and (env.friction <= 1.1).all()
    assert np.unique(env.friction).size == 16
    for _ in range(10):  # spawned 5 mm up: lands after ~4 steps
        env.step(torch.zeros(16, 12))
    ground = env.info.ground_geom
    feet = set(env.info.foot_geoms.tolist())
    for i in (0, 7, 15):
        data = env.batch.get_data(i)
        contacts = [c for c in data.contact[: data.ncon] if ground in c.geom]
        assert len(contacts) == 4 and all(set(c.geom.tolist()) - {ground} <= feet for c in contacts)
        for c in contacts:
            assert c.friction[0] == pytest.approx(env.friction[i], rel=1e-12)


def test_soft_env_fallback_ground_uses_the_reports_0_3():
    env = make_env(env_cfg("contact=soft", "terrain=flat"), num_envs=2, seed=0)
    # Put the feet on the rigid ground under the soil to make MuJoCo contacts.
    env.qpos[:, 2] = env.info.stand_height_m - 0.002
    env.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
    env.batch.step(nstep=1, stage=mujoco.mjtStage.mjSTAGE_VEL)
    data = env.batch.get_data(0)
    contacts = [c for c in data.contact[: data.ncon] if env.info.ground_geom in c.geom]
    assert len(contacts) == 4
    for c in contacts:
        assert c.friction[0] == pytest.approx(0.3, rel=1e-12)
