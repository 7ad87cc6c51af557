"""The rest state (stick anchors on RFT) on one hemisphere foot moved along a prescribed
path over flat soil (surface z = 0): slow presses slip at RFT's intrusion force, slow
pull-outs are never pushed up, unloading gives back at most the stick spring's energy; and
the kernel's normal probe is RFT for a translation along the soil normal.

Notation: R = 3 cm foot radius, d the depth of the dome's lowest point, k and c the stick
spring's stiffness and damping (RFTParams defaults, 5e4 N/m and 20 N s/m).
"""

import numpy as np
import pytest

from lunarexp.contact.foot_mesh import mesh_faces
from lunarexp.contact.rest import RestState
from lunarexp.contact.rft import (
    RFTParams,
    hemisphere_foot,
    rft_foot_wrenches,
    rft_foot_wrenches_numpy,
)
from lunarexp.contact.rft_kernel import pack_faces

from test_rft_wrench import F32_REL, _random_states, sphere_cap_lift_n

R = 0.03
FACES = mesh_faces(hemisphere_foot(R))
PACKED = pack_faces(*FACES)
PARAMS = RFTParams()
DT = 1 / 800
ZETA = 2.08e5
# The flat cap's faces (outward normal +z), all at depth d - R once the foot is deeper than R.
TOP_AREA_M2 = FACES[2][FACES[1][:, 2] > 0.999].sum()


def follow(depths_m, zeta=ZETA, params=PARAMS):
    """Move the foot (upright, no spin) through the lowest-point depths given at 800 Hz,
    velocity the finite difference of the path. Returns the vertical soil force (N) at each
    sample, and the velocity (m/s, z up)."""
    state = RestState(1)
    z = R - np.asarray(depths_m)  # origin height above the surface
    vz = np.gradient(z, DT)
    force, torque, depth = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1)
    fz = np.zeros(len(z))
    for i in range(len(z)):
        state.wrenches(
            PACKED,
            np.array([[0.0, 0.0, z[i]]]),
            np.eye(3)[None],
            np.array([[0.0, 0.0, vz[i]]]),
            np.zeros((1, 3)),
            np.zeros((1, 3)),
            np.array([[0.0, 0.0, 1.0]]),
            np.array([zeta]),
            params,
            force,
            torque,
            depth,
        )
        assert np.all(np.abs(force[0, :2]) < F32_REL * max(abs(force[0, 2]), 1.0))  # symmetric
        fz[i] = force[0, 2]
    return fz, vz


def ramp(d0, d1, speed_m_s):
    n = int(round(abs(d1 - d0) / (speed_m_s * DT)))
    return np.linspace(d0, d1, n + 1)


def test_slow_press_slips_at_the_intrusion_force_and_slow_pull_out_is_never_pushed_up():
    # Press at 1 cm/s (5x under v_static, so stuck throughout) to 20 mm, then pull out at
    # 2 cm/s. Pressing, the spring's trial force grows by k v dt = 0.6 N a substep, past the
    # soil's limit, so the foot slips at RFT's intrusion force at its depth, whatever the
    # speed (Li's model is rate independent): the sphere-cap integral (test_rft_wrench).
    press, pull = ramp(0.0, 0.02, 0.01), ramp(0.02, -0.001, 0.02)
    fz, vz = follow(np.concatenate([press, pull[1:]]))
    n = len(press)
    for i in (n // 2, n - 2):
        assert fz[i] == pytest.approx(sphere_cap_lift_n(ZETA, R, press[i]), rel=0.06)
    # Pulled up, the stuck foot unloads along its spring: the force falls by k |dz| from
    # its value at the turn and is gone after at most F / k of travel (0.08 mm here); from
    # there on the dome (flat top above the surface) has no leading face: exactly 0.
    f_turn = fz[n - 1]
    unload_steps = int(np.ceil(f_turn / PARAMS.stick_stiffness_n_m / (0.02 * DT))) + 1
    assert np.all(np.diff(fz[n - 1 :]) <= 1e-12)
    assert np.all(fz[n + unload_steps :] == 0.0)
    # The work the soil gives back is at most the spring's energy at the turn, F^2 / (2 k).
    returned_j = np.sum(fz[n:] * vz[n:] * DT)
    assert 0.0 <= returned_j <= f_turn**2 / (2 * PARAMS.stick_stiffness_n_m) * 1.05


@pytest.mark.parametrize("speed_m_s", [0.001, 0.02])
def test_buried_foot_pulled_out_slowly_is_held_down_by_the_extraction_stress(speed_m_s):
    # Pressed to 40 mm, the flat top is 10 mm under. Pulled up, only the top's faces lead
    # (horizontal, beta = 0, gamma = -pi/2): alpha_z = A00 + A10 - B01 - B11 - B-11 = -0.25,
    # so the soil pulls the foot down with 0.25 zeta (d - R) A_top, at any speed.
    press, pull = ramp(0.0, 0.04, 0.01), ramp(0.04, 0.033, speed_m_s)
    fz, _ = follow(np.concatenate([press, pull[1:]]))
    after = len(press) + len(pull) // 2
    d = pull[len(pull) // 2]
    assert fz[after:].max() < 0.0
    assert fz[after - 1] == pytest.approx(-0.25 * ZETA * (d - R) * TOP_AREA_M2, rel=F32_REL + 1e-3)


def test_pure_rft_setting_gives_a_resting_foot_no_support():
    # v_static = 0 turns the rest state off: the foot held still 20 mm deep has no force.
    depths = np.concatenate([ramp(0.0, 0.02, 0.1), np.full(50, 0.02)])
    fz, _ = follow(depths, params=RFTParams(v_static_m_s=0.0))
    assert fz[len(depths) - 40 :].max() == 0.0
    fz_rest, _ = follow(depths)
    assert fz_rest[-1] > 0.0  # the rest state holds it


def test_normal_probe_is_rft_for_a_translation_along_the_soil_normal():
    # The kernel's second output must be what the numpy reference gives a foot translated
    # along -sign x soil normal (no spin), on random poses and slopes; and computing it must
    # not change the first output.
    pos, rot, v, w, point, normal, zeta = _random_states(48, np.random.default_rng(8))
    sign = np.resize([1.0, -1.0, 0.0], 48)
    probe = np.zeros((48, 3))
    got = rft_foot_wrenches(
        *FACES, pos, rot, v, w, point, normal, zeta, normal_sign=sign, normal_force_out=probe
    )
    along = -sign[:, None] * normal
    ref = rft_foot_wrenches_numpy(*FACES, pos, rot, along, np.zeros((48, 3)), point, normal, zeta)[
        0
    ]
    assert np.count_nonzero(probe[:, 0]) > 16
    assert np.all(probe[sign == 0.0] == 0.0)
    scale = np.linalg.norm(ref, axis=1, keepdims=True)
    assert np.all(np.abs(probe - ref) <= F32_REL * scale)
    alone = rft_foot_wrenches(*FACES, pos, rot, v, w, point, normal, zeta)
    for a, b in zip(got, alone, strict=True):
        assert np.array_equal(a, b)
