"""Each reward term against a hand-made snapshot of two environments.

Expected values are worked out in the comments from the term definitions of the report's
reward table (kernels exp(-|e|^2 / 0.25), squared penalties).
"""

from __future__ import annotations

import math

import numpy as np

from lunarexp.envs.gait_clock import foot_swing_progress
from lunarexp.rewards import TERMS, StepSnapshot

from .reward_snapshots import N, snapshot

COVERED: set[str] = set()
"""Terms with a hand-computed test below, filled as the module is imported (so the check at
the end holds whichever tests run, in whatever order)."""


def covers(*names: str):
    COVERED.update(names)
    return lambda test: test


def check(name: str, snap: StepSnapshot, expected, **params):
    value = TERMS[name](snap, **params)
    assert value.shape == (N,)
    np.testing.assert_allclose(value, expected, rtol=1e-12, atol=1e-15)


@covers("track_lin_vel")
def test_track_lin_vel_is_a_gaussian_of_the_planar_error():
    cmd = np.array([[0.5, 0.0, 0.0], [0.2, 0.0, 0.0]])
    # env 0: error (0.3, -0.1) -> |e|^2 = 0.1 -> exp(-0.4); vertical velocity is ignored.
    # env 1: standing still under 0.2 m/s -> exp(-0.04 / 0.25) = exp(-0.16) = 0.852
    # (docs/conventions.md, "Tracking width").
    v = np.array([[0.2, 0.1, 0.7], [0.0, 0.0, 0.0]])
    check("track_lin_vel", snapshot(cmd=cmd, base_linvel_b=v), [math.exp(-0.4), math.exp(-0.16)])


@covers("track_lin_vel")
def test_track_lin_vel_width_comes_from_params():
    cmd = np.array([[0.2, 0.0, 0.0]] * N)
    check("track_lin_vel", snapshot(cmd=cmd), [math.exp(-0.04 / 0.1)] * N, sigma_sq=0.1)


@covers("track_yaw_rate")
def test_track_yaw_rate_is_a_gaussian_of_the_yaw_rate_error():
    cmd = np.array([[0.0, 0.0, 0.5], [1.0, 1.0, -0.25]])
    w = np.array([[0.4, 0.4, 0.0], [0.0, 0.0, -0.25]])  # roll/pitch rates ignored
    # env 0: e = 0.5 -> exp(-0.25 / 0.25) = e^-1; env 1: e = 0 -> 1.
    check("track_yaw_rate", snapshot(cmd=cmd, base_angvel_b=w), [math.exp(-1.0), 1.0])


@covers("flat_orientation")
def test_flat_orientation_is_zero_level_and_two_minus_two_cos_tilt():
    theta = 0.3
    g = np.array([[math.sin(theta), 0.0, -math.cos(theta)], [0.0, 0.0, 1.0]])
    # tilt theta: |(0,0,-1) - (sin t, 0, -cos t)|^2 = sin^2 t + (1 - cos t)^2 = 2 - 2 cos t;
    # upside down: |(0, 0, -2)|^2 = 4.
    check("flat_orientation", snapshot(projected_gravity_b=g), [2 - 2 * math.cos(theta), 4.0])
    check("flat_orientation", snapshot(), [0.0, 0.0])


@covers("joint_limit_violation")
def test_joint_limit_violation_sums_squared_excess_on_both_sides():
    q = np.zeros((N, 12))
    q[0, 0] = 1.1  # 0.1 above q_max = 1
    q[0, 5] = -1.2  # 0.2 below q_min = -1
    q[1, 3] = 0.99  # inside
    check("joint_limit_violation", snapshot(q=q), [0.1**2 + 0.2**2, 0.0])


@covers("undesired_contact")
def test_undesired_contact_counts_bodies():
    check("undesired_contact", snapshot(undesired_contacts=np.array([3, 0])), [3.0, 0.0])


@covers("foot_impact_velocity")
def test_foot_impact_velocity_sums_vz_squared_of_touching_down_feet_only():
    touchdown = np.array([[True, False, True, False], [False] * 4])
    vel = np.zeros((N, 4, 3))
    vel[0, 0] = [0.5, 0.0, -0.3]
    vel[0, 1] = [0.0, 0.0, -1.0]  # not touching down: not counted
    vel[0, 2] = [0.0, 0.2, -0.4]
    vel[1, :, 2] = -2.0  # no touchdown in env 1
    # 0.3^2 + 0.4^2 = 0.25 (horizontal velocity does not count)
    check("foot_impact_velocity", snapshot(foot_touchdown=touchdown, foot_vel_w=vel), [0.25, 0.0])


@covers("joint_torque")
def test_joint_torque_is_sum_of_squared_torques():
    tau = np.zeros((N, 12))
    tau[0] = 2.0
    tau[1, :3] = [1.0, -2.0, 3.0]
    check("joint_torque", snapshot(torque_nm=tau), [12 * 4.0, 1 + 4 + 9])


@covers("joint_acceleration")
def test_joint_acceleration_is_sum_of_squared_accelerations():
    qdd = np.zeros((N, 12))
    qdd[0, :3] = 10.0
    check("joint_acceleration", snapshot(qddot=qdd), [300.0, 0.0])


@covers("action_rate")
def test_action_rate_is_squared_change_of_action():
    a = np.full((N, 12), 0.5)
    last = np.zeros((N, 12))
    last[1] = 0.5
    check("action_rate", snapshot(action=a, last_action=last), [12 * 0.25, 0.0])


@covers("total_power")
def test_total_power_squares_the_positive_joint_powers_with_no_recovery():
    tau = np.full((N, 12), 2.0)
    qdot = np.full((N, 12), 0.5)
    qdot[1, 6:] = -0.5  # half the joints brake (-1 W each): no power comes back
    # env 0: (12 x 2 x 0.5)^2 = 144 W^2; env 1: (6 x 1 W + 6 x 0 W)^2 = 36 W^2
    # (a signed sum would cancel to 0 and leave the braking unpenalised).
    check("total_power", snapshot(torque_nm=tau, qdot=qdot), [144.0, 36.0])


@covers("total_power")
def test_total_power_is_zero_when_every_joint_brakes():
    tau = np.full((N, 12), 1.5)
    qdot = np.full((N, 12), -2.0)
    tau[1, :4] = -1.5  # env 1: four joints push (+3 W each), eight brake
    # env 0: all max(-3 W, 0) = 0; env 1: (4 x 3 W)^2 = 144 W^2.
    check("total_power", snapshot(torque_nm=tau, qdot=qdot), [0.0, 144.0])


@covers("lin_vel_progress")
def test_lin_vel_progress_is_speed_along_the_command_over_command_speed_clipped():
    cmd = np.array([[0.2, 0.0, 0.0], [0.3, 0.4, 0.0]])
    # env 0: standing still under 0.2 m/s -> 0 (no dead band reward);
    # env 1: |c| = 0.5, v = (0.3, 0.4) / 2 -> v.c / |c|^2 = (0.045 + 0.08) / 0.25 = 0.5.
    v = np.array([[0.0, 0.0, 0.0], [0.15, 0.2, 0.3]])
    check("lin_vel_progress", snapshot(cmd=cmd, base_linvel_b=v), [0.0, 0.5])
    # faster than asked is clipped to 1, backwards to -1; commands under 0.05 m/s give 0.
    cmd = np.array([[0.2, 0.0, 0.0], [0.0, 0.04, 0.0]])
    v = np.array([[0.6, 0.0, 0.0], [0.0, -1.0, 0.0]])
    check("lin_vel_progress", snapshot(cmd=cmd, base_linvel_b=v), [1.0, 0.0])
    check(
        "lin_vel_progress",
        snapshot(
            cmd=np.array([[0.2, 0.0, 0.0]] * N), base_linvel_b=np.array([[-0.5, 0.0, 0.0]] * N)
        ),
        [-1.0] * N,
    )


def test_lin_vel_progress_with_an_overshoot_slope_peaks_at_the_commanded_speed():
    # 0.2 m/s asked. Slope 1: 0.3 m/s is r = 1.5 -> 1.5 - 0.5 = 0.5, as 0.1 m/s (r = 0.5)
    # is; 0.7 m/s is r = 3.5 -> 1 - 2.5 = -1.5, clipped to -1. Slope 0.5: 0.3 m/s -> 0.75.
    cmd = np.array([[0.2, 0.0, 0.0]] * N)
    fast = snapshot(cmd=cmd, base_linvel_b=np.array([[0.3, 0.0, 0.0], [0.7, 0.0, 0.0]]))
    check("lin_vel_progress", fast, [0.5, -1.0], overshoot_slope=1.0)
    check("lin_vel_progress", fast, [0.75, -0.25], overshoot_slope=0.5)
    slow = snapshot(cmd=cmd, base_linvel_b=np.array([[0.1, 0.0, 0.0], [0.2, 0.0, 0.0]]))
    check("lin_vel_progress", slow, [0.5, 1.0], overshoot_slope=1.0)


@covers("lin_vel_z")
def test_lin_vel_z_is_squared_vertical_base_velocity():
    v = np.array([[1.0, 1.0, 0.3], [0.0, 0.0, -0.2]])
    check("lin_vel_z", snapshot(base_linvel_b=v), [0.09, 0.04])


@covers("ang_vel_xy")
def test_ang_vel_xy_is_squared_roll_and_pitch_rate():
    w = np.array([[0.3, 0.4, 5.0], [0.0, 0.0, 0.0]])
    check("ang_vel_xy", snapshot(base_angvel_b=w), [0.25, 0.0])


def test_every_registered_term_has_a_hand_computed_test():
    assert COVERED == set(TERMS), f"untested terms: {set(TERMS) - COVERED}"


@covers("feet_air_time")
def test_feet_air_time_pays_swings_longer_than_the_target_at_touchdown_only():
    cmd = np.array([[0.2, 0.0, 0.0], [0.0, 0.0, 0.3]])  # env 1: turning on the spot
    touchdown = np.array([[True, True, False, False], [True, False, False, False]])
    air = np.array([[0.40, 0.10, 0.90, 0.0], [0.60, 0.0, 0.0, 0.0]])
    # env 0: (0.40 - 0.25) + (0.10 - 0.25) = 0.0 (foot 2 is still in the air: not paid yet);
    # env 1: planar command 0 < 0.05 m/s -> 0 whatever its feet do.
    check(
        "feet_air_time",
        snapshot(cmd=cmd, foot_touchdown=touchdown, foot_air_time_s=air),
        [0.0, 0.0],
    )
    # a target of 0.1 s: 0.30 + 0.00 = 0.30.
    check(
        "feet_air_time",
        snapshot(cmd=cmd, foot_touchdown=touchdown, foot_air_time_s=air),
        [0.30, 0.0],
        target_s=0.1,
    )


@covers("gait_phase")
def test_gait_phase_pays_a_trot_of_the_target_swing_height_and_charges_standing():
    # Phase 0.25, duty 0.5: fl and rr are a quarter into stance (target 0); rl and fr are
    # at foot phase 0.75, halfway through their swing: target 0.03 sin(pi / 2) = 0.03 m.
    phase = np.full(N, 0.25)
    clock = dict(gait_phase=phase, foot_swing_progress=foot_swing_progress(phase, 0.5))
    trot = np.array([[0.0, 0.03, 0.0, 0.03], [0.0, 0.03, 0.0, 0.03]])
    check("gait_phase", snapshot(**clock, foot_clearance_m=trot), [1.0, 1.0])
    # Standing on all four: two feet 0.03 m below their target, exp(-2 x 9e-4 / 4e-4).
    check("gait_phase", snapshot(**clock, foot_clearance_m=np.zeros((N, 4))), [math.exp(-4.5)] * 2)
    # Stance feet sunk 5 cm into soil are not an error; a stance foot 1 cm up is.
    sunk = trot.copy()
    sunk[0, [0, 2]] = -0.05
    sunk[1, 0] = 0.01
    check("gait_phase", snapshot(**clock, foot_clearance_m=sunk), [1.0, math.exp(-1e-4 / 4e-4)])
    # A swing foot (rl, target 0.03 m) still 2 cm deep in the soil: read as on the surface
    # by default, (0 - 0.03)^2 = 9e-4; with sunk_swing_weight 1 its depth counts,
    # (-0.02 - 0.03)^2 = 2.5e-3; the sunk stance feet stay free either way.
    deep = sunk.copy()
    deep[:, 1] = -0.02
    deep[1, 0] = -0.05
    check("gait_phase", snapshot(**clock, foot_clearance_m=deep), [math.exp(-9e-4 / 4e-4)] * 2)
    check(
        "gait_phase",
        snapshot(**clock, foot_clearance_m=deep),
        [math.exp(-2.5e-3 / 4e-4)] * 2,
        sunk_swing_weight=1.0,
    )


@covers("swing_foot_depth")
def test_swing_foot_depth_sums_the_depth_of_swing_feet_only():
    # Phase 0.25, duty 0.5: fl, rr in stance, rl, fr in swing (as above). Env 0: stance
    # feet 5 cm deep (free), rl 2 cm deep, fr 1 cm up (free): 0.02 m. Env 1: rl 3 cm and fr
    # 1 mm deep: 0.031 m.
    phase = np.full(N, 0.25)
    h = np.array([[-0.05, -0.02, -0.05, 0.01], [0.0, -0.03, 0.02, -0.001]])
    check(
        "swing_foot_depth",
        snapshot(
            gait_phase=phase,
            foot_clearance_m=h,
            foot_swing_progress=foot_swing_progress(phase, 0.5),
        ),
        [0.02, 0.031],
    )
    # Duty 0.8 at phase 0.25: fl, rr at foot phase 0.25 and rl, fr at 0.75, all in stance.
    check(
        "swing_foot_depth",
        snapshot(
            gait_phase=phase,
            foot_clearance_m=h,
            foot_swing_progress=foot_swing_progress(phase, 0.8),
        ),
        [0.0, 0.0],
    )


def test_clock_terms_need_the_clock_and_share_its_duty():
    import pytest

    from lunarexp.config import ConfigError, compose

    with pytest.raises(ConfigError, match="reward.weights.swing_foot_depth: reads the gait clock"):
        compose(["scale=smoke", "+reward.weights.swing_foot_depth=-1"])
    compose(["scale=smoke", "+reward.weights.gait_phase=1", "+reward.weights.swing_foot_depth=-1"])
    # Both read the clock's swing phases; the duty is the clock's (gait_phase's) alone.
    with pytest.raises(
        ConfigError, match=r"reward.params.swing_foot_depth.duty: swing_foot_depth takes no"
    ):
        compose(
            [
                "scale=smoke",
                "+reward.weights.gait_phase=1",
                "+reward.weights.swing_foot_depth=-1",
                "+reward.params.swing_foot_depth.duty=0.6",
            ]
        )


def test_swing_progress_follows_the_diagonal_pairs_of_a_trot():
    # Feet (fl, rl, rr, fr); phase 0: fl, rr start stance, rl, fr at foot phase 0.5, the
    # swing's start (progress 0); 0.75: fl, rr halfway through swing, rl, fr at 0.25
    # (stance); duty 0.6 at phase 0.8: fl, rr at 0.8, half of the 0.4 swing, rl, fr at 0.3.
    progress = foot_swing_progress(np.array([0.0, 0.75]), duty=0.5)
    np.testing.assert_allclose(progress, [[0, 0, 0, 0], [0.5, 0, 0.5, 0]], atol=1e-15)
    np.testing.assert_allclose(
        foot_swing_progress(np.array([0.8]), 0.6), [[0.5, 0, 0.5, 0]], atol=1e-15
    )


def test_gait_clock_runs_only_with_the_gait_phase_term_on():
    from omegaconf import OmegaConf

    from lunarexp.rewards import gait_clock_hz

    def reward(weights, params=None):
        return OmegaConf.create({"weights": weights, "params": params or {}})

    assert gait_clock_hz(reward({"track_lin_vel": 1.0})) == 0.0
    assert gait_clock_hz(reward({"gait_phase": 0.0})) == 0.0
    assert gait_clock_hz(reward({"gait_phase": 1.0})) == 2.0  # the term's default
    assert gait_clock_hz(reward({"gait_phase": 1.0}, {"gait_phase": {"frequency_hz": 1.5}})) == 1.5
    from lunarexp.rewards import gait_clock_params

    assert gait_clock_params(reward({"gait_phase": 1.0})) == (2.0, 0.0, 0.5)
    clock = {"gait_phase": {"hz_per_m_s": 2.0, "duty": 0.6}}
    assert gait_clock_params(reward({"gait_phase": 1.0}, clock)) == (2.0, 2.0, 0.6)
    assert gait_clock_params(reward({"gait_phase": 0.0}, {"gait_phase": {"hz_per_m_s": 2.0}}))[
        :2
    ] == (0.0, 0.0)
