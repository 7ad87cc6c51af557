"""Observation layout of the report's table: policy 66 = 7 past base angular velocities
(oldest first) + angular velocity + projected gravity + 0.5 x command + q + qdot + last
action; critic 48 = base linear velocity + the same shared terms without the history.

The physics step is replaced by writes of chosen states, so every slot is compared with a
value set by the test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from lunarexp.envs import make_env

from .conftest import env_cfg

N = 2
# policy slots
HIST, ANGVEL, GRAV, CMD, Q, QDOT, ACT = (
    slice(0, 21),
    slice(21, 24),
    slice(24, 27),
    slice(27, 30),
    slice(30, 42),
    slice(42, 54),
    slice(54, 66),
)
# critic slots
C_LINVEL, C_ANGVEL, C_GRAV, C_CMD, C_Q, C_QDOT, C_ACT = (
    slice(0, 3),
    slice(3, 6),
    slice(6, 9),
    slice(9, 12),
    slice(12, 24),
    slice(24, 36),
    slice(36, 48),
)


@pytest.fixture
def env():
    return make_env(env_cfg(), num_envs=N, seed=0)


def _yaw_quat(yaw):
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def _write_state_instead_of_physics(env, writes):
    """Replace the physics substeps by ``writes(k)`` for the k-th step (1, 2, ...)."""
    counter = {"k": 0}

    def fake_physics():
        counter["k"] += 1
        writes(counter["k"])

    env._physics_step = fake_physics


def test_observation_sizes_are_66_and_48(env):
    obs = env.get_observations()
    assert obs["policy"].shape == (N, 66)
    assert obs["critic"].shape == (N, 48)
    obs, _, _, _ = env.step(torch.zeros(N, 12))
    assert obs["policy"].shape == (N, 66)
    assert obs["critic"].shape == (N, 48)


def test_policy_seeing_the_base_linear_velocity_gets_it_after_the_history():
    env = make_env(env_cfg("env.policy_sees_base_linvel=true"), num_envs=N, seed=0)
    yaw = 0.5
    v_w = np.array([0.3, -0.2, 0.1])

    def moving(k):
        env.qpos[:, 3:7] = _yaw_quat(yaw)
        env.qvel[:, :3] = v_w

    _write_state_instead_of_physics(env, moving)
    obs, _, _, _ = env.step(torch.zeros(N, 12))
    assert obs["policy"].shape == (N, 69) and obs["critic"].shape == (N, 48)
    # World velocity into the base frame yawed by 0.5 rad: R_z(yaw)^T v.
    c, s = math.cos(yaw), math.sin(yaw)
    v_b = [c * v_w[0] + s * v_w[1], -s * v_w[0] + c * v_w[1], v_w[2]]
    np.testing.assert_allclose(obs["policy"][:, 21:24], [v_b] * N, atol=1e-6)
    np.testing.assert_allclose(obs["critic"][:, C_LINVEL], [v_b] * N, atol=1e-6)
    # The report's terms follow, shifted by 3: the same values as the critic's.
    np.testing.assert_allclose(obs["policy"][:, 24:69], obs["critic"][:, 3:48])


def test_level_base_projects_gravity_straight_down_whatever_its_yaw(env):
    def level_yawed(k):
        env.qpos[0, 3:7] = _yaw_quat(0.7)
        env.qpos[1, 3:7] = _yaw_quat(-2.0)

    _write_state_instead_of_physics(env, level_yawed)
    obs, _, _, _ = env.step(torch.zeros(N, 12))
    np.testing.assert_allclose(obs["policy"][:, GRAV], [[0, 0, -1]] * N, atol=1e-6)
    np.testing.assert_allclose(obs["critic"][:, C_GRAV], [[0, 0, -1]] * N, atol=1e-6)


def test_rolled_base_projects_gravity_into_its_frame(env):
    theta = 0.3

    def rolled(k):
        env.qpos[:, 3:7] = [math.cos(theta / 2), math.sin(theta / 2), 0.0, 0.0]

    _write_state_instead_of_physics(env, rolled)
    obs, _, _, _ = env.step(torch.zeros(N, 12))
    # R_x(theta)^T (0, 0, -1) = (0, -sin theta, -cos theta)
    np.testing.assert_allclose(
        obs["policy"][:, GRAV], [[0, -math.sin(theta), -math.cos(theta)]] * N, atol=1e-6
    )


def test_command_slot_is_half_the_command(env):
    cmd = np.array([[0.8, -0.4, 0.6], [-1.0, 0.2, -0.1]])
    env.set_commands(cmd)
    obs = env.get_observations()
    np.testing.assert_allclose(obs["policy"][:, CMD], 0.5 * cmd, atol=1e-7)
    np.testing.assert_allclose(obs["critic"][:, C_CMD], 0.5 * cmd, atol=1e-7)


def test_joint_slots_equal_joint_qpos_qvel_and_action_slot_the_action(env):
    q = np.linspace(-0.5, 0.5, 12)
    qd = np.linspace(2.0, -2.0, 12)

    def joints(k):
        env.qpos[:, env.info.qpos_joints] = q
        env.qvel[:, env.info.qvel_joints] = qd

    _write_state_instead_of_physics(env, joints)
    action = torch.linspace(-1.0, 1.0, 12).repeat(N, 1)
    obs, _, _, _ = env.step(action)
    for slot_q, slot_qd, slot_a, group in (
        (Q, QDOT, ACT, "policy"),
        (C_Q, C_QDOT, C_ACT, "critic"),
    ):
        np.testing.assert_allclose(obs[group][:, slot_q], np.tile(q, (N, 1)), atol=1e-6)
        np.testing.assert_allclose(obs[group][:, slot_qd], np.tile(qd, (N, 1)), atol=1e-6)
        np.testing.assert_allclose(obs[group][:, slot_a], action.numpy(), atol=1e-6)


def test_critic_linear_velocity_is_in_the_base_frame(env):
    def yawed_moving(k):
        env.qpos[:, 3:7] = _yaw_quat(math.pi / 2)
        env.qvel[:, :3] = [0.3, 0.0, 0.1]  # world frame (free joint linear velocity)

    _write_state_instead_of_physics(env, yawed_moving)
    obs, _, _, _ = env.step(torch.zeros(N, 12))
    # world +x seen from a base yawed by +90 degrees is its -y
    np.testing.assert_allclose(obs["critic"][:, C_LINVEL], [[0.0, -0.3, 0.1]] * N, atol=1e-6)


def test_angular_velocity_history_holds_the_seven_previous_steps_oldest_first(env):
    def omega(k):
        return np.array([0.01, 0.02, -0.03]) * k  # omega(0) = 0: the reset state is at rest

    def angular(k):
        env.qvel[:, 3:6] = omega(k)  # free joint: angular velocity in the base frame

    _write_state_instead_of_physics(env, angular)
    for t in range(1, 11):
        obs, _, done, _ = env.step(torch.zeros(N, 12))
        assert not done.any()
        policy = obs["policy"].numpy()
        np.testing.assert_allclose(policy[:, ANGVEL], np.tile(omega(t), (N, 1)), atol=1e-7)
        # report: [omega(t - 7 dt) ... omega(t - dt)]; before the reset there was rest (0)
        expected = np.concatenate([omega(max(t - 7 + j, 0)) for j in range(7)])
        np.testing.assert_allclose(
            policy[:, HIST], np.tile(expected, (N, 1)), atol=1e-7, err_msg=f"step {t}"
        )


def test_gait_clock_appends_sin_and_cos_of_its_phase_to_both_observations():
    env = make_env(
        env_cfg("+reward.weights.gait_phase=1.0", "+reward.params.gait_phase.frequency_hz=1.25"),
        num_envs=N,
        seed=0,
    )
    obs = env.get_observations()
    assert obs["policy"].shape == (N, 68) and obs["critic"].shape == (N, 50)
    # Phase 0 at reset: sin 0, cos 1.
    np.testing.assert_allclose(obs["policy"][:, 66:].numpy(), [[0.0, 1.0]] * N, atol=1e-7)
    for _ in range(10):
        obs, _, _, _ = env.step(torch.zeros(N, 12))
    # 10 steps of 0.02 s at 1.25 Hz: phase 0.25, a quarter turn.
    np.testing.assert_allclose(env.gait_clock.phase, 0.25)
    np.testing.assert_allclose(obs["policy"][:, 66:].numpy(), [[1.0, 0.0]] * N, atol=1e-6)
    np.testing.assert_allclose(obs["critic"][:, 48:].numpy(), [[1.0, 0.0]] * N, atol=1e-6)
    env.reset_idx(np.array([0]))
    np.testing.assert_allclose(
        env.get_observations()["policy"][0, 66:].numpy(), [0.0, 1.0], atol=1e-7
    )


def test_gait_clock_frequency_rises_with_the_commanded_speed():
    env = make_env(
        env_cfg(
            "+reward.weights.gait_phase=1.0",
            "+reward.params.gait_phase.frequency_hz=1.0",
            "+reward.params.gait_phase.hz_per_m_s=2.5",
        ),
        num_envs=N,
        seed=0,
    )
    # Env 0 commanded (0.3, 0.4) m/s (0.5 m/s planar, yaw rate not counted): 1 + 2.5 x 0.5
    # = 2.25 Hz; the others stand: 1 Hz. 10 steps of 0.02 s: phases 0.45 and 0.2.
    commands = np.zeros((N, 3))
    commands[0] = [0.3, 0.4, 0.5]
    env.set_commands(commands)
    for _ in range(10):
        env.step(torch.zeros(N, 12))
    np.testing.assert_allclose(env.gait_clock.phase, [0.45] + [0.2] * (N - 1))


def test_standing_feet_have_zero_clearance_on_rigid_ground(env):
    # The default pose stands the foot spheres on the ground (a fraction of a mm of contact
    # penetration after settling).
    from lunarexp.envs.gait_clock import foot_clearances_m

    for _ in range(20):
        env.step(torch.zeros(N, 12))
    feet = env.site_xpos[:, env.info.foot_sites]
    clearance = foot_clearances_m(feet, env.ground_under, float(env.cfg.robot.foot_radius_m))
    np.testing.assert_allclose(clearance, 0.0, atol=2e-3)
