"""RFT wrench on one foot and the batched kernel: analytic lift, symmetry, bounds, agreement
with the numpy reference."""

import subprocess
import sys
import tempfile
from pathlib import Path

import numba
import numpy as np
import pytest

from lunarexp.contact.foot_mesh import mesh_faces
from lunarexp.contact.rft import (
    RFTParams,
    hemisphere_foot,
    rft_foot_wrenches,
    rft_foot_wrenches_numpy,
    rotmat_from_quat_wxyz,
    wrench_on_flat_ground,
)

R = 0.03
MESH = hemisphere_foot(R)
FACES = mesh_faces(MESH)
IDENTITY = [1.0, 0.0, 0.0, 0.0]
# The kernel's face loop runs in float32 (rft_kernel module docstring). Summing ~700 face
# forces with unit roundoff 6e-8 bounds the error at ~700 x 6e-8 = 4e-5 of the foot's force
# (torques: times R) against a float64 reference.
F32_REL = 5e-5
ZERO = [0.0, 0.0, 0.0]


def sphere_cap_lift_n(zeta_n_m3, radius_m, depth_m):
    """Lift on a hemisphere (dome down) pressed vertically to depth d (lowest point).

    Element at polar angle t from the bottom pole: outward normal (sin t cos p, sin t sin p,
    -cos t), so in its segment frame beta = atan2(sin t, cos t) = t and gamma = pi/2;
    its depth is (d - R) + R cos t; it is submerged for cos t > u0 = max(1 - d/R, 0).
    Horizontal stresses cancel by symmetry, leaving
      F = zeta int int (d - R + R cos t) alpha_z(t, pi/2) R^2 sin t dp dt,
    with alpha_z(t, pi/2) = 0.564 + 0.436 cos 2t = 0.128 + 0.872 u^2 (u = cos t):
      F = 2 pi zeta R^2 int_{u0}^{1} (a + R u)(c0 + c2 u^2) du,  a = d - R,
        = 2 pi zeta R^2 [a c0 (1-u0) + R c0 (1-u0^2)/2 + a c2 (1-u0^3)/3 + R c2 (1-u0^4)/4].
    """
    u0 = max(1.0 - depth_m / radius_m, 0.0)
    a, c0, c2 = depth_m - radius_m, 0.128, 0.872
    integral = (
        a * c0 * (1 - u0)
        + radius_m * c0 * (1 - u0**2) / 2
        + a * c2 * (1 - u0**3) / 3
        + radius_m * c2 * (1 - u0**4) / 4
    )
    return 2 * np.pi * zeta_n_m3 * radius_m**2 * integral


def _waterline_band_height_m(depth_m):
    """Height of the latitude band (8 bands of pi/16) that the soil surface cuts."""
    theta_w = np.arccos(max(1 - depth_m / R, 0.0))
    k = min(int(theta_w / (np.pi / 16)), 7)
    return R * (np.cos(k * np.pi / 16) - np.cos((k + 1) * np.pi / 16))


def test_force_is_exactly_zero_above_the_soil():
    for z in (R + 1e-6, 0.001, 0.5):  # lowest point above the surface
        force, torque = wrench_on_flat_ground(
            MESH, [0.1, -0.2, z + R], IDENTITY, [0.3, 0, -1.0], [1, 2, 3], 2e7
        )
        assert np.all(force == 0.0) and np.all(torque == 0.0)
    out = rft_foot_wrenches(
        *FACES,
        np.array([[0, 0, 1.0]]),
        np.eye(3)[None],
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        np.array([[0, 0, 1.0]]),
        np.ones(1),
    )
    assert np.all(out[0] == 0.0) and out[2][0] == 0.0


@pytest.mark.parametrize("depth_over_r", [0.25, 0.5, 0.75, 1.0, 1.3])
@pytest.mark.parametrize("speed_m_s", [0.001, 0.2])  # RFT is rate independent: slow and fast
def test_vertical_lift_matches_sphere_cap_integral(depth_over_r, speed_m_s):
    d = depth_over_r * R
    zeta = 1e6
    force, _ = wrench_on_flat_ground(MESH, [0, 0, R - d], IDENTITY, [0, 0, -speed_m_s], ZERO, zeta)
    expected = sphere_cap_lift_n(zeta, R, d)
    # Centroid quadrature misses part of the band the surface cuts (height h): about
    # (h/d)^2 / 4 of the lift on average, at most twice that; plus the inscribed mesh's
    # area deficit (< 1.5 %, test_foot_mesh).
    h = _waterline_band_height_m(d)
    tol = 0.5 * (h / d) ** 2 + 0.015
    assert force[2] == pytest.approx(expected, rel=min(tol, 0.06))
    assert abs(force[0]) < F32_REL * force[2] and abs(force[1]) < F32_REL * force[2]


@pytest.mark.parametrize("heading_deg", [0, 60, 135, 250, 315])
def test_horizontal_drag_opposes_horizontal_motion(heading_deg):
    h = np.deg2rad(heading_deg)
    v = 0.3 * np.array([np.cos(h), np.sin(h), 0.0])
    force, _ = wrench_on_flat_ground(MESH, [0, 0, R - 0.02], IDENTITY, v, ZERO, 2.1e5)
    assert np.dot(force[:2], v[:2]) < 0
    # Planar model: the drag lies in the plane of soil normal and motion, no side force.
    side = np.cross([0, 0, 1.0], v / 0.3)
    assert abs(np.dot(force, side)) < 1e-6 * np.linalg.norm(force)


def _yaw_quat(psi):
    return np.array([np.cos(psi / 2), 0, 0, np.sin(psi / 2)])


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def test_wrench_rotates_with_the_foot_under_yaw():
    rng = np.random.default_rng(3)
    for _ in range(5):
        pos = np.array([*rng.normal(size=2) * 0.1, rng.uniform(-0.01, 0.01)])
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        v, w = rng.normal(size=3) * 0.3, rng.normal(size=3) * 2
        force, torque = wrench_on_flat_ground(MESH, pos, quat, v, w, 1e6)
        assert np.linalg.norm(force) > 0
        for psi in (0.7, -2.1, np.pi):
            rz = rotmat_from_quat_wxyz(_yaw_quat(psi))
            f2, t2 = wrench_on_flat_ground(
                MESH, rz @ pos, _quat_mul(_yaw_quat(psi), quat), rz @ v, rz @ w, 1e6
            )
            np.testing.assert_allclose(f2, rz @ force, atol=F32_REL * np.linalg.norm(force))
            np.testing.assert_allclose(t2, rz @ torque, atol=F32_REL * np.linalg.norm(force) * R)


def _random_states(n, rng):
    pos = np.column_stack([rng.normal(size=(n, 2)) * 0.05, rng.uniform(-0.03, 0.04, n)])
    rot = rotmat_from_quat_wxyz(rng.normal(size=(n, 4)))
    # Feet at rest (no force: Li's model alone), slow and fast.
    v = rng.normal(size=(n, 3)) * rng.choice([0.0, 0.02, 0.3], size=(n, 1))
    w = rng.normal(size=(n, 3)) * rng.choice([0.0, 0.5, 3.0], size=(n, 1))
    tilt = np.deg2rad(rng.uniform(0, 25, n))
    az = rng.uniform(0, 2 * np.pi, n)
    normal = np.column_stack([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
    point = np.column_stack([pos[:, :2], rng.normal(size=n) * 0.005])
    zeta = rng.choice([2.1e5, 6e5, 2.15e7], size=n)
    return pos, rot, v, w, point, normal, zeta


def test_kernel_matches_numpy_reference_on_random_states():
    rng = np.random.default_rng(4)
    state = _random_states(32, rng)
    params = RFTParams(max_force_n=np.inf)
    got = rft_foot_wrenches(*FACES, *state, params)
    ref = rft_foot_wrenches_numpy(*FACES, *state, params)
    assert np.count_nonzero(got[2]) > 16  # most feet in contact
    _assert_wrenches_agree(got, ref)
    _assert_wrenches_agree(
        rft_foot_wrenches(*FACES, *state), rft_foot_wrenches_numpy(*FACES, *state)
    )


def _assert_wrenches_agree(got, ref):
    scale = np.linalg.norm(ref[0], axis=1, keepdims=True)
    assert np.all(np.abs(got[0] - ref[0]) <= F32_REL * scale)
    assert np.all(np.abs(got[1] - ref[1]) <= F32_REL * scale * R)
    np.testing.assert_allclose(got[2], ref[2], atol=1e-8)  # float32 centroids: ~2e-9 m


def test_kernel_gives_identical_results_with_one_thread():
    rng = np.random.default_rng(5)
    state = _random_states(64, rng)
    many = [a.copy() for a in rft_foot_wrenches(*FACES, *state)]
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = rft_foot_wrenches(*FACES, *state)
    finally:
        numba.set_num_threads(threads)
    for a, b in zip(many, one, strict=True):
        assert np.array_equal(a, b)


def test_depth_beyond_soil_layer_is_clipped():
    # Dome entirely deeper than the layer (its rim 6 cm down, layer 5 cm): every dome face
    # sees depth 0.05 m, so F = zeta D 2 pi R^2 int_0^1 (0.128 + 0.872 u^2) du
    #                        = zeta D 2 pi R^2 (0.128 + 0.872 / 3).
    zeta, layer = 2.1e5, 0.05
    expected = zeta * layer * 2 * np.pi * R**2 * (0.128 + 0.872 / 3)
    down = [0.0, 0.0, -0.1]  # pressed straight down
    f6, _ = wrench_on_flat_ground(MESH, [0, 0, -0.06], IDENTITY, down, ZERO, zeta)
    f10, _ = wrench_on_flat_ground(MESH, [0, 0, -0.10], IDENTITY, down, ZERO, zeta)
    assert f6[2] == pytest.approx(expected, rel=0.015)  # area deficit of the mesh
    np.testing.assert_array_equal(f6, f10)


def test_force_cap_scales_the_whole_wrench():
    # Report's zeta, 2 cm deep and dragged: ~1 kN uncapped, far above the 218.7 N cap.
    args = (MESH, [0, 0, R - 0.02], IDENTITY, [0.4, 0.1, -0.1], [0.5, -1.0, 2.0], 2.15e7)
    free_f, free_t = wrench_on_flat_ground(*args, params=RFTParams(max_force_n=np.inf))
    cap_f, cap_t = wrench_on_flat_ground(*args)
    scale = 218.7 / np.linalg.norm(free_f)
    assert scale < 1
    assert np.linalg.norm(cap_f) == pytest.approx(218.7, rel=1e-12)
    np.testing.assert_allclose(cap_f, scale * free_f, rtol=1e-12)
    np.testing.assert_allclose(cap_t, scale * free_t, rtol=1e-12)


def test_pure_rft_gives_no_support_at_rest():
    # The kernel is Li's model as published: no leading face without motion. What holds a
    # resting foot is the rest state (lunarexp.contact.rest, tests/contact/test_rest.py).
    force, torque = wrench_on_flat_ground(MESH, [0, 0, R - 0.02], IDENTITY, ZERO, ZERO, 2.1e5)
    assert np.all(force == 0.0) and np.all(torque == 0.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_press_along_the_soil_normal_rotates_with_soil_and_foot(seed):
    # Motion along the soil normal: Li's plane is the one holding each face normal. Turning
    # soil, foot and motion together by Q turns the wrench by Q and scales it by the
    # gravity-angle factor |n_soil . e_z| (module docstring). In the foot frame the motion
    # is then along the normal only to rounding, which must not pick a plane of its own.
    q = rotmat_from_quat_wxyz(np.random.default_rng(seed).normal(size=4))
    if q[2, 2] < 0.5:  # keep the slope under 60 degrees
        q = q @ np.diag([1.0, -1.0, -1.0]) if q[2, 2] < 0 else q
    pos_up = np.array([[0.0, 0.0, R - 0.015]])
    one = np.ones(1)

    def press(rot):
        return rft_foot_wrenches(
            *FACES,
            pos_up @ rot.T,
            rot[None],
            np.array([[0, 0, -0.2]]) @ rot.T,
            np.zeros((1, 3)),
            np.zeros((1, 3)),
            rot[None, :, 2],
            1e6 * one,
        )

    f_up, t_up, _ = press(np.eye(3))
    f_q, t_q, _ = press(q)
    g = abs(q[2, 2])
    np.testing.assert_allclose(f_q[0], g * q @ f_up[0], atol=F32_REL * np.linalg.norm(f_up))
    np.testing.assert_allclose(t_q[0], g * q @ t_up[0], atol=F32_REL * np.linalg.norm(f_up) * R)


def test_kernel_gives_identical_results_in_another_process():
    # A run replays bit for bit only if every process runs the same machine code (the
    # kernel is compiled per process; see the note at its definition).
    code = (
        "import numpy as np, sys\n"
        "from lunarexp.contact.foot_mesh import mesh_faces\n"
        "from lunarexp.contact.rft import hemisphere_foot, rft_foot_wrenches\n"
        "state = [np.asarray(a) for a in np.load(sys.argv[1]).values()]\n"
        "out = rft_foot_wrenches(*mesh_faces(hemisphere_foot(0.03)), *state)\n"
        "np.save(sys.argv[2], np.concatenate([a.ravel() for a in out]))\n"
    )
    state = _random_states(64, np.random.default_rng(6))
    here = np.concatenate([a.ravel() for a in rft_foot_wrenches(*FACES, *state)])
    with tempfile.TemporaryDirectory() as tmp:
        np.savez(Path(tmp) / "state.npz", *state)
        subprocess.run(
            [sys.executable, "-c", code, str(Path(tmp) / "state.npz"), str(Path(tmp) / "out.npy")],
            check=True,
            timeout=300,
        )
        there = np.load(Path(tmp) / "out.npy")
    assert np.array_equal(here, there)


@pytest.mark.parametrize("omega_y", [2.0, -2.0])
def test_face_velocity_is_omega_cross_r(omega_y):
    """One horizontal face (normal down, area A) at r = (L, 0, 0) from the foot origin, the
    origin at rest, spinning about +y at omega_y: rigid-body kinematics gives the face
    v = omega x r = (0, 0, -omega_y L), so omega_y > 0 drives it straight down (gamma =
    pi/2, lift zeta x alpha_z(0, pi/2) x d x A = zeta d A) and omega_y < 0 pulls it
    straight up, away from its normal: a trailing face, no stress. The transposed product
    r x omega would swap the two. Torque about the origin: r x F."""
    length_m, area_m2, depth_m, zeta = 0.05, 1e-4, 0.01, 2.0e5
    force, torque, _ = rft_foot_wrenches(
        np.array([[length_m, 0.0, 0.0]]),
        np.array([[0.0, 0.0, -1.0]]),
        np.array([area_m2]),
        np.array([[0.0, 0.0, -depth_m]]),
        np.eye(3)[None],
        np.zeros((1, 3)),
        np.array([[0.0, omega_y, 0.0]]),
        np.zeros((1, 3)),
        np.array([[0.0, 0.0, 1.0]]),
        np.array([zeta]),
    )
    lift_n = zeta * depth_m * area_m2 if omega_y > 0 else 0.0
    np.testing.assert_allclose(force[0], [0.0, 0.0, lift_n], rtol=F32_REL, atol=1e-12)
    np.testing.assert_allclose(torque[0], [0.0, -length_m * lift_n, 0.0], rtol=F32_REL, atol=1e-12)
