"""RewardManager: weight x dt x curriculum factor, zero weights skipped, names checked."""

from __future__ import annotations

import numpy as np
import pytest
from omegaconf import OmegaConf

from lunarexp.config import compose
from lunarexp.rewards import RewardManager

from .reward_snapshots import snapshot

DT = 0.02  # 50 Hz control period (report)


def reward_cfg(weights, smoothing=(), scale_by_dt=True, params=None):
    return OmegaConf.create(
        dict(
            weights=weights, smoothing=list(smoothing), params=params or {}, scale_by_dt=scale_by_dt
        )
    )


def moving_snapshot():
    a = np.full((2, 12), 0.5)  # action_rate = 12 x 0.25 = 3
    w = np.array([[0.3, 0.4, 0.0], [0.0, 0.0, 0.0]])  # ang_vel_xy = 0.25, 0
    return snapshot(action=a, base_angvel_b=w)


def test_total_is_weight_times_term_times_control_period():
    m = RewardManager(reward_cfg({"action_rate": -0.08, "ang_vel_xy": 2.0}), DT)
    total, parts = m.compute(moving_snapshot())
    # action_rate: -0.08 x 3 x 0.02 = -4.8e-3; ang_vel_xy: 2 x 0.25 x 0.02 = 0.01 (env 0)
    np.testing.assert_allclose(parts["action_rate"], [-4.8e-3, -4.8e-3], rtol=1e-12)
    np.testing.assert_allclose(parts["ang_vel_xy"], [0.01, 0.0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(total, [0.01 - 4.8e-3, -4.8e-3], rtol=1e-12)


def test_without_dt_scaling_the_weight_multiplies_the_term_alone():
    m = RewardManager(reward_cfg({"action_rate": -0.08}, scale_by_dt=False), DT)
    total, _ = m.compute(moving_snapshot())
    np.testing.assert_allclose(total, [-0.24, -0.24], rtol=1e-12)


def test_curriculum_factor_scales_only_the_smoothing_group():
    m = RewardManager(
        reward_cfg({"action_rate": -0.08, "ang_vel_xy": 2.0}, smoothing=["action_rate"]), DT
    )
    m.curriculum_factor = 0.25
    total, parts = m.compute(moving_snapshot())
    np.testing.assert_allclose(parts["action_rate"], [-1.2e-3] * 2, rtol=1e-12)  # x 0.25
    np.testing.assert_allclose(parts["ang_vel_xy"], [0.01, 0.0], rtol=1e-12, atol=1e-15)
    m.curriculum_factor = 0.0
    total, parts = m.compute(moving_snapshot())
    np.testing.assert_allclose(parts["action_rate"], [0.0, 0.0])


def test_zero_weight_terms_are_not_computed():
    m = RewardManager(reward_cfg({"action_rate": 0.0, "ang_vel_xy": 1.0}), DT)
    nan_actions = snapshot(action=np.full((2, 12), np.nan))  # would poison action_rate
    total, parts = m.compute(nan_actions)
    assert "action_rate" not in parts
    assert np.isfinite(total).all()


@pytest.mark.parametrize(
    "weights, smoothing", [({"bogus": 1.0}, []), ({"action_rate": 1.0}, ["not_a_term"])]
)
def test_unknown_term_names_are_rejected(weights, smoothing):
    with pytest.raises(KeyError, match="bogus|not_a_term"):
        RewardManager(reward_cfg(weights, smoothing), DT)


def test_report_preset_builds_every_weighted_term():
    cfg = compose([])
    m = RewardManager(cfg.reward, DT)
    assert set(m.weights) == {
        "track_lin_vel",
        "track_yaw_rate",
        "flat_orientation",
        "joint_limit_violation",
        "undesired_contact",
        "foot_impact_velocity",
        "joint_torque",
        "joint_acceleration",
        "action_rate",
        "total_power",
    }
    _, parts = m.compute(snapshot())
    # Level, motionless, zero command: tracking terms at their maximum, every penalty zero.
    np.testing.assert_allclose(parts["track_lin_vel"], [1.0 * DT] * 2)
    np.testing.assert_allclose(parts["track_yaw_rate"], [0.5 * DT] * 2)
    for name in set(parts) - {"track_lin_vel", "track_yaw_rate"}:
        np.testing.assert_allclose(parts[name], 0.0, err_msg=name)


def test_term_parameters_come_from_config_over_the_signature_defaults():
    from lunarexp.rewards.terms import term_params_of, track_lin_vel

    assert term_params_of(track_lin_vel) == {"sigma_sq": 0.25}
    snap = snapshot(cmd=np.array([[0.2, 0.0, 0.0]] * 2))  # standing still: |e|^2 = 0.04
    default = RewardManager(reward_cfg({"track_lin_vel": 1.0}, scale_by_dt=False), DT)
    narrow = RewardManager(
        reward_cfg(
            {"track_lin_vel": 1.0}, scale_by_dt=False, params={"track_lin_vel": {"sigma_sq": 0.04}}
        ),
        DT,
    )
    np.testing.assert_allclose(default.compute(snap)[0], [np.exp(-0.16)] * 2, rtol=1e-12)
    np.testing.assert_allclose(narrow.compute(snap)[0], [np.exp(-1.0)] * 2, rtol=1e-12)


@pytest.mark.parametrize(
    "override, message",
    [
        (
            "+reward.params.track_lin_vel.width=0.1",
            "reward.params.track_lin_vel.width: track_lin_vel takes sigma_sq",
        ),
        (
            "+reward.params.flat_orientation.k=1",
            "reward.params.flat_orientation.k: flat_orientation takes no parameters",
        ),
        ("+reward.params.no_such_term.k=1", "reward.params.no_such_term: unknown reward term"),
        (
            "reward.params.track_lin_vel.sigma_sq=0",
            "reward.params.track_lin_vel.sigma_sq = 0.0: must be > 0",
        ),
    ],
)
def test_bad_term_parameters_are_refused_at_start_up_naming_the_key(override, message):
    from lunarexp.config import ConfigError

    with pytest.raises(ConfigError) as info:
        compose([override])
    assert message in str(info.value)
