"""Zero actions on flat ground: the robot stands at its default pose, without a reset.

Derivation of the height band (RobotConfig defaults; pitch p = 0.4, knee k = -1.8 rad):
* Stand height h0 = -(0.22 sin p + 0.24 sin(p + k)) + 0.03 = 0.1808 m (feet touching z = 0).
* Static sag of the PD joints (kp = 30 Nm/rad) under a quarter of the lunar weight,
  W / 4 = 13.5 x 1.62 / 4 = 5.47 N per foot: the pitch joint carries W/4 x (0.22 cos p +
  0.24 cos(p + k)) = 5.47 x 0.2434 = 1.33 Nm -> 0.0444 rad, the knee W/4 x 0.24 cos(p + k) =
  0.223 Nm -> 0.0074 rad; the base drops by 0.2434 x 0.0444 + 0.0408 x 0.0074 = 11.1 mm.
* Soft: the soil surface lies contact.soil_depth_m (s) above the rigid ground and the feet
  rest D below it, D between the static spherical-cap depth (20.4 mm at zeta 2.08e5) and
  the plastic landing bound (46.2 mm; both in test_soft_contact), so h = h0 + s - D - sag.
Spawn is 5 mm above the (soil) surface.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from lunarexp.envs import make_env

from .conftest import env_cfg
from .test_soft_contact import plastic_landing_depth_m, resting_depth_m

N = 2
STEPS = 100  # 2 s at 50 Hz
P, K = 0.4, -1.8
H0 = -(0.22 * math.sin(P) + 0.24 * math.sin(P + K)) + 0.03
LOAD_N = 13.5 * 1.62 / 4
LEVER_PITCH = 0.22 * math.cos(P) + 0.24 * math.cos(P + K)
LEVER_KNEE = 0.24 * math.cos(P + K)
DQ_PITCH = LOAD_N * LEVER_PITCH / 30.0
DQ_KNEE = LOAD_N * LEVER_KNEE / 30.0
SAG = LEVER_PITCH * DQ_PITCH + LEVER_KNEE * DQ_KNEE


def run_standing(contact: str):
    env = make_env(env_cfg(f"contact={contact}", "terrain=flat"), num_envs=N, seed=0)
    heights, q_dev, dones = [], [], 0
    for _ in range(STEPS):
        _, _, done, _ = env.step(torch.zeros(N, 12))
        dones += int(done.sum())
        heights.append(env.base_pos_w[:, 2].copy())
        q_dev.append(np.abs(env.q - env.info.default_q).max())
    return env, np.array(heights), max(q_dev), dones


@pytest.fixture(scope="module")
def rigid_run():
    return run_standing("rigid")


@pytest.fixture(scope="module")
def soft_run():
    return run_standing("soft")


def test_derived_stand_height_matches_the_model(rigid_run):
    env, _, _, _ = rigid_run
    assert env.info.stand_height_m == pytest.approx(H0, abs=1e-9)
    assert SAG == pytest.approx(0.0111, abs=2e-4)


@pytest.mark.parametrize("run", ["rigid_run", "soft_run"])
def test_zero_actions_stand_for_two_seconds_without_reset(request, run):
    env, heights, q_dev, dones = request.getfixturevalue(run)
    assert dones == 0
    assert env.divergence_resets == 0
    assert (env.episode_length_buf.numpy() == STEPS).all()
    # Pose: joints within twice the derived static deflection of the pitch joint (0.044 rad),
    # base level within 1 degree.
    assert q_dev < 2 * DQ_PITCH
    assert (-env.projected_gravity_b[:, 2] > math.cos(math.radians(1.0))).all()


def test_rigid_base_height_stays_in_the_derived_band(rigid_run):
    _, heights, _, _ = rigid_run
    # Throughout: never above the spawn (h0 + 5 mm), never sagging more than twice the
    # static estimate (landing transient).
    assert heights.max() <= H0 + 0.005 + 1e-4
    assert heights.min() >= H0 - 2 * SAG
    # Settled (last 0.2 s): h0 - sag within 30 % of the sag (linearised PD deflection).
    np.testing.assert_allclose(heights[-10:], H0 - SAG, atol=0.3 * SAG)


def test_soft_base_height_stays_in_the_derived_band(soft_run):
    env, heights, _, _ = soft_run
    soil_m = env.soil_offset_m
    sink_m = soil_m - (env.foot_positions_w()[..., 2] - 0.03)  # lowest points below the soil
    assert (sink_m > 0.98 * resting_depth_m(2.08e5)).all()
    assert (sink_m < plastic_landing_depth_m(2.08e5, 0.005 + SAG)).all()
    assert heights.max() <= H0 + soil_m + 0.005 + 1e-4
    # The feet never go through the soil layer to the rigid ground.
    assert heights.min() > H0 - 2 * SAG
    assert (env.foot_sinkage_m < soil_m).all()
    expected = H0 + soil_m - sink_m.mean(axis=1) - SAG
    np.testing.assert_allclose(heights[-10:], np.broadcast_to(expected, (10, N)), atol=0.3 * SAG)
