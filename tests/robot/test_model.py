"""The MjSpec quadruped: masses, gravity, reflected inertia, joint limits, morphology sweeps.

Expected values are worked out by hand from the report's numbers (base 4.5 kg, aluminium
links 0.2 kg/m, lunar gravity 1.62 m/s^2, DT50M gear ratio 18) and the RobotConfig defaults
(yaw link 0.06 m, thigh 0.22 m, shank 0.24 m, motor 0.7 kg, foot 0.046 kg, rotor 1e-5 kg m^2,
default pose (yaw, pitch, knee) = (0, 0.4, -1.8) rad).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from lunarexp.config import compose
from lunarexp.robot.model import FOOT_NAMES, JOINT_NAMES, build_model


@pytest.fixture(scope="module")
def cfg():
    return compose([])


@pytest.fixture(scope="module")
def default_model(cfg):
    return build_model(cfg.robot, cfg.contact.physics_hz, cfg.env.gravity_m_s2)


def _keyframe_data(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    return data


def test_total_mass_is_the_reports_13_5_kg(default_model):
    model, info = default_model
    # base 4.5 + 12 motors x 0.7 + 4 legs x 0.2 kg/m x (0.06 + 0.22 + 0.24) m + 4 feet x 0.046
    # = 4.5 + 8.4 + 0.416 + 0.184 = 13.5 kg (report: 13.5 kg).
    expected_kg = 4.5 + 12 * 0.7 + 4 * 0.2 * (0.06 + 0.22 + 0.24) + 4 * 0.046
    assert expected_kg == pytest.approx(13.5, abs=1e-12)
    base = model.body("base").id
    assert model.body_subtreemass[base] == pytest.approx(13.5, abs=1e-9)
    assert model.body_subtreemass[0] == pytest.approx(13.5, abs=1e-9)  # ground adds nothing
    assert info.total_mass_kg == pytest.approx(13.5, abs=1e-9)


def test_gravity_is_lunar_and_points_down(default_model):
    model, _ = default_model
    np.testing.assert_allclose(model.opt.gravity, [0.0, 0.0, -1.62], atol=1e-12)


def test_joint_armature_is_rotor_inertia_times_gear_ratio_squared(default_model):
    model, _ = default_model
    # reflected inertia = 1e-5 kg m^2 x 18^2 = 3.24e-3 kg m^2
    for name in JOINT_NAMES:
        dof = model.jnt_dofadr[model.joint(name).id]
        assert model.dof_armature[dof] == pytest.approx(3.24e-3, rel=1e-12), name


def test_joint_ranges_are_radians_as_configured(default_model):
    model, _ = default_model
    expected = {"yaw": (-0.9, 0.9), "pitch": (-0.6, 1.6), "knee": (-2.7, 0.0)}
    for name in JOINT_NAMES:
        lo, hi = expected[name.split("_")[1]]
        # Read as degrees (MjSpec's default) these would shrink by pi/180: e.g. knee [-0.047, 0].
        np.testing.assert_allclose(model.jnt_range[model.joint(name).id], [lo, hi], atol=1e-12)
        assert model.jnt_limited[model.joint(name).id]


def _active_limits(model, data):
    """{joint id: signed distance to its limit} of the active joint-limit constraints."""
    return {
        int(data.efc_id[i]): float(data.efc_pos[i])
        for i in range(data.nefc)
        if data.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_LIMIT_JOINT
    }


def test_default_pose_is_inside_every_joint_range(default_model):
    model, _ = default_model
    data = _keyframe_data(model)
    # Knee -1.8 rad lies well inside [-2.7, 0]; with degree-converted limits it would be
    # 1.75 rad beyond its limit and every knee and pitch limit would be active.
    assert _active_limits(model, data) == {}


@pytest.mark.parametrize(
    "joint, q_rad, violation_rad",
    [
        ("fl_knee", 0.05, 0.05),  # upper limit 0: 0.05 rad beyond
        ("rr_pitch", 1.65, 0.05),  # upper limit 1.6
        ("fr_yaw", -0.95, 0.05),  # lower limit -0.9
    ],
)
def test_joint_limit_constraint_activates_beyond_its_range(
    default_model, joint, q_rad, violation_rad
):
    model, _ = default_model
    data = _keyframe_data(model)
    jid = model.joint(joint).id
    data.qpos[model.jnt_qposadr[jid]] = q_rad
    mujoco.mj_forward(model, data)
    active = _active_limits(model, data)
    assert set(active) == {jid}
    # MuJoCo's limit distance is negative by the amount of violation.
    assert active[jid] == pytest.approx(-violation_rad, abs=1e-12)


def _foot_geometry(cfg_robot):
    model, info = build_model(cfg_robot, 400.0, 1.62)
    data = _keyframe_data(model)
    feet = np.array([data.site_xpos[model.site(n).id] for n in FOOT_NAMES])
    base = data.xpos[model.body("base").id]
    reach = np.linalg.norm(feet[:, :2] - base[:2], axis=1)
    return model, info, feet, base, reach


def test_longer_thigh_changes_reach_height_and_mass_by_hand_computed_amounts(cfg):
    model0, info0, feet0, base0, reach0 = _foot_geometry(cfg.robot)
    longer = compose(["robot.thigh_m=0.3"])
    model1, info1, feet1, base1, reach1 = _foot_geometry(longer.robot)
    pitch, knee = 0.4, -1.8
    # Radial reach = hip radius + yaw link + thigh cos(pitch) + shank cos(pitch + knee):
    # 0.17 + 0.06 + 0.22 cos 0.4 + 0.24 cos(-1.4) = 0.4734 m by default.
    reach_default = 0.17 + 0.06 + 0.22 * math.cos(pitch) + 0.24 * math.cos(pitch + knee)
    np.testing.assert_allclose(reach0, reach_default, atol=1e-9)
    # +0.08 m of thigh adds 0.08 cos 0.4 = 0.0737 m of reach ...
    np.testing.assert_allclose(reach1 - reach0, 0.08 * math.cos(pitch), atol=1e-9)
    # ... and, the thigh pointing 0.4 rad upwards, lowers the base by 0.08 sin 0.4 = 0.0312 m
    # for the feet to touch the ground (foot centres at z = foot radius 0.03 in keyframe 0).
    np.testing.assert_allclose(feet0[:, 2], 0.03, atol=1e-9)
    np.testing.assert_allclose(feet1[:, 2], 0.03, atol=1e-9)
    assert base1[2] - base0[2] == pytest.approx(-0.08 * math.sin(pitch), abs=1e-9)
    # Mass: 0.2 kg/m x 0.08 m = 0.016 kg more per thigh, 4 thighs: +0.064 kg.
    assert info1.total_mass_kg - info0.total_mass_kg == pytest.approx(4 * 0.2 * 0.08, abs=1e-9)
