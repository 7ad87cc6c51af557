"""The foot force the stance rule reads: a mean over the control step for both contact models."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from lunarexp.envs import make_env

from .conftest import env_cfg


def test_rigid_foot_force_is_the_mean_of_the_substep_readings_when_measuring():
    # Two copies of one rigid env take the same control steps: one measuring, one stepped
    # here substep by substep (the trajectory is bit-identical either way) while its touch
    # sensors are read after every substep.
    cfg = env_cfg()
    measured, manual = (make_env(cfg, num_envs=2, seed=3) for _ in range(2))
    measured.measure_physics_rate = True
    rng = np.random.default_rng(0)
    for _ in range(15):
        action = rng.normal(0.0, 0.3, (2, 12)).astype(np.float32).astype(np.float64)
        measured.step(torch.as_tensor(action, dtype=torch.float32))
        manual.ctrl[:] = cfg.env.action_scale * action + manual.info.default_q
        readings = []
        for _ in range(manual.substeps):
            manual.batch.step(nstep=1, stage=mujoco.mjtStage.mjSTAGE_VEL)
            readings.append(manual.sensordata[:, manual.info.sensor_foot_touch].copy())
        np.testing.assert_allclose(
            measured.foot_normal_force_n, np.mean(readings, axis=0), rtol=1e-12, atol=1e-12
        )


def test_standing_robot_mean_foot_forces_carry_its_lunar_weight():
    # Standing still on flat ground, the four mean vertical foot forces add up to the
    # weight, 13.5 kg x 1.62 m/s^2 = 21.87 N, on rigid ground and on the soil alike.
    for contact in ("rigid", "soft"):
        env = make_env(env_cfg(f"contact={contact}"), num_envs=1, seed=0)
        env.measure_physics_rate = True
        for _ in range(100):  # 2 s: the drop from the spawn height has settled
            env.step(torch.zeros(1, 12))
        assert env.foot_normal_force_n.sum() == pytest.approx(13.5 * 1.62, rel=0.02), contact
