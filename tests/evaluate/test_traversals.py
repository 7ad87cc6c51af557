"""Evaluation traversals: what a diverged simulation leaves in the record, and how joint
torque and power are read (physics-rate interval means or the step-end reading)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lunarexp.config import compose
from lunarexp.envs.quadruped_env import QuadrupedEnv
from lunarexp.evaluate.traversals import _rollout_rows, run_scenario


def test_a_diverged_traversal_is_recorded_up_to_the_step_before_and_flagged(monkeypatch):
    cfg = compose(["runtime.sim_threads=1", "scale.eval_duration_scale=0.02"])
    scenario = cfg.eval.scenarios[0]  # slow: 50 s x 0.02 = 1 s = 50 steps
    real = QuadrupedEnv._diverged
    calls = {"n": 0}

    def diverge_env1_at_step_3(self):
        bad = real(self)
        if calls["n"] == 3:
            bad[1] = True  # env 1's step 3 "blows up"; the env resets it to the spawn
        calls["n"] += 1
        return bad

    monkeypatch.setattr(QuadrupedEnv, "_diverged", diverge_env1_at_step_3)
    policy = lambda obs: torch.zeros(obs["policy"].shape[0], 12)  # noqa: E731
    tr = run_scenario(cfg, policy, scenario, n=3, seed=5)
    assert tr.diverged.tolist() == [False, True, False]
    assert not tr.fell.any()
    assert tr.length.tolist() == [50, 3, 50]  # steps 0, 1, 2 kept; the diverged one is not
    metrics, joints, _, steps = _rollout_rows(cfg, tr, 1, mass_kg=13.5)
    assert steps == 3 and len(joints["torque_nm"]) == 3 * 12
    assert 0.0 <= metrics["distance_m"] < 0.05  # 3 steps of standing, not a jump to spawn


def test_a_traversal_diverged_at_its_first_step_stores_no_samples(monkeypatch):
    cfg = compose(["runtime.sim_threads=1", "scale.eval_duration_scale=0.002"])
    real = QuadrupedEnv._diverged

    def diverge_env0_first(self):
        bad = real(self)
        bad[0] |= self.episode_length_buf[0].item() == 1
        return bad

    monkeypatch.setattr(QuadrupedEnv, "_diverged", diverge_env0_first)
    policy = lambda obs: torch.zeros(obs["policy"].shape[0], 12)  # noqa: E731
    tr = run_scenario(cfg, policy, cfg.eval.scenarios[0], n=2, seed=5)
    assert tr.diverged.tolist() == [True, False] and tr.length[0] == 0
    metrics, joints, _, steps = _rollout_rows(cfg, tr, 0, mass_kg=13.5)
    assert steps == 0 and len(joints["torque_nm"]) == 0
    assert metrics["distance_m"] == 0.0
    assert np.isnan(metrics["mcot"])  # no distance: cost of transport undefined


def test_physics_rate_columns_feed_the_energy_and_step_end_stays_an_option():
    policy = lambda obs: torch.zeros(obs["policy"].shape[0], 12)  # noqa: E731
    traces, cfgs = {}, {}
    for sampling in ("physics", "step_end"):
        cfgs[sampling] = cfg = compose(
            [
                "runtime.sim_threads=1",
                "scale.eval_duration_scale=0.01",
                f"eval.power_sampling={sampling}",
            ]
        )
        traces[sampling] = run_scenario(cfg, policy, cfg.eval.scenarios[0], n=2, seed=5)
    phys, end = traces["physics"], traces["step_end"]
    np.testing.assert_array_equal(phys.torque_nm, end.torque_nm)  # one trajectory, two readings
    assert (phys.power_sampling, end.power_sampling) == ("physics", "step_end")
    # step_end: the interval of one reading, at the step's end.
    np.testing.assert_allclose(end.joint_means["torque_abs_max_nm"], np.abs(end.torque_nm))
    np.testing.assert_allclose(end.joint_means["power_net_w"], end.torque_nm * end.qdot_rad_s)
    # Each substep's |tau| is at most the peak and its mean square at least the squared mean.
    assert (phys.joint_means["torque_abs_max_nm"] >= phys.joint_means["torque_abs_mean_nm"]).all()
    assert (
        phys.joint_means["torque_sq_mean_nm2"]
        >= phys.joint_means["torque_abs_mean_nm"] ** 2 * (1 - 1e-12)
    ).all()
    metrics, joints, feet, steps = _rollout_rows(cfgs["physics"], phys, 0, mass_kg=13.5)
    # E_mech = sum over steps and joints of the interval-mean P_mech x dt (rectangle rule).
    assert metrics["mech_energy_j"] == pytest.approx(
        phys.joint_means["power_mech_w"][0, :steps].sum() * phys.dt_s
    )
    np.testing.assert_array_equal(
        joints["torque_abs_max_nm"], phys.joint_means["torque_abs_max_nm"][0, :steps].ravel()
    )
    assert not feet["bottomed"].any() and metrics["bottomed_fraction"] == 0.0  # rigid ground


def test_distance_is_the_low_passed_path_and_the_raw_length_is_kept():
    cfg = compose(["runtime.sim_threads=1", "scale.eval_duration_scale=0.1"])  # slow: 5 s
    policy = lambda obs: torch.zeros(obs["policy"].shape[0], 12)  # noqa: E731
    tr = run_scenario(cfg, policy, cfg.eval.scenarios[0], n=1, seed=5)
    # Replace the recorded path by 0.2 m/s along x with 1 cm of lateral sway at 1.5 Hz over
    # the 250 steps (5 s, 1 m): the raw polyline is longer by the factor
    # 1 + k^2/4 - 3 k^4/64 + 5 k^6/256 (k = 2 pi f A / v = 0.471) = 1.0534; the 1 s
    # moving average leaves +k^2 sinc(1.5)^2 / 4 = +0.25 %.
    t = np.arange(tr.base_xy_m.shape[1]) * tr.dt_s
    tr.base_xy_m[0] = np.stack([0.2 * t, 0.01 * np.sin(2 * np.pi * 1.5 * t)], axis=-1)
    metrics, _, _, steps = _rollout_rows(cfg, tr, 0, mass_kg=13.5)
    assert steps == 250
    k2 = (2 * np.pi * 1.5 * 0.01 / 0.2) ** 2
    assert metrics["path_length_m"] == pytest.approx(
        1.0 * (1 + k2 / 4 - 3 * k2**2 / 64 + 5 * k2**3 / 256), rel=1e-3
    )
    assert metrics["distance_m"] == pytest.approx(1.0, rel=0.01)
    commanded_m = np.hypot(*tr.commands[0, :2]) * 5.0  # the side command adds to the path
    assert metrics["net_tracking_error"] == pytest.approx(
        abs(metrics["distance_m"] - commanded_m) / commanded_m
    )


def test_stored_stance_is_the_stance_rule_on_the_recorded_force():
    from lunarexp.analysis.gait import StanceRule, stance_from_force

    cfg = compose(["runtime.sim_threads=1", "scale.eval_duration_scale=0.04"])  # 2 s
    policy = lambda obs: torch.zeros(obs["policy"].shape[0], 12)  # noqa: E731
    tr = run_scenario(cfg, policy, cfg.eval.scenarios[0], n=2, seed=5)
    expected = stance_from_force(tr.foot_force_n, tr.dt_s, StanceRule.from_config(cfg.eval.stance))
    np.testing.assert_array_equal(tr.foot_contact, expected)
    # Spawned 5 mm above the ground, the robot falls for up to sqrt(2 x 0.005 / 1.62) =
    # 0.079 s, about 4 steps; standing on all four feet after that, it stays in stance.
    assert tr.foot_contact[:, 10:].all()
    _, _, feet, _ = _rollout_rows(cfg, tr, 1, mass_kg=13.5)
    np.testing.assert_array_equal(feet["contact"], expected[1].ravel())
