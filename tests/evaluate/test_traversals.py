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
        cfgs[sampling] = cfg = compose(["runtime.sim_threads=1", "scale.eval_duration_scale=0.01",
                                        f"eval.power_sampling={sampling}"])
        traces[sampling] = run_scenario(cfg, policy, cfg.eval.scenarios[0], n=2, seed=5)
    phys, end = traces["physics"], traces["step_end"]
    np.testing.assert_array_equal(phys.torque_nm, end.torque_nm)  # one trajectory, two readings
    assert (phys.power_sampling, end.power_sampling) == ("physics", "step_end")
    # step_end: the interval of one reading, at the step's end.
    np.testing.assert_allclose(end.joint_means["torque_abs_max_nm"], np.abs(end.torque_nm))
    np.testing.assert_allclose(end.joint_means["power_net_w"], end.torque_nm * end.qdot_rad_s)
    # Each substep's |tau| is at most the peak and its mean square at least the squared mean.
    assert (phys.joint_means["torque_abs_max_nm"] >= phys.joint_means["torque_abs_mean_nm"]).all()
    assert (phys.joint_means["torque_sq_mean_nm2"]
            >= phys.joint_means["torque_abs_mean_nm"] ** 2 * (1 - 1e-12)).all()
    metrics, joints, feet, steps = _rollout_rows(cfgs["physics"], phys, 0, mass_kg=13.5)
    # E_mech = sum over steps and joints of the interval-mean P_mech x dt (rectangle rule).
    assert metrics["mech_energy_j"] == pytest.approx(
        phys.joint_means["power_mech_w"][0, :steps].sum() * phys.dt_s)
    np.testing.assert_array_equal(joints["torque_abs_max_nm"],
                                  phys.joint_means["torque_abs_max_nm"][0, :steps].ravel())
    assert not feet["bottomed"].any() and metrics["bottomed_fraction"] == 0.0  # rigid ground
