"""3D-RFT (lunarexp.contact.rft3d): media scale, reduction to a planar RFT and agreement with
Li's fit, invariants (opposes motion, zero above the soil, turns with the foot, side force
out of plane), the hemisphere's cap integral, bounds, kernel against the angle-form numpy
reference, and the dropped foot's energy on the 3D model."""

import numba
import numpy as np
import pytest
from test_rft_mujoco import G_MOON, MASS_KG, drop

from lunarexp.config import compose
from lunarexp.contact.foot_mesh import mesh_faces
from lunarexp.contact.rft import (
    _unit_stress_numpy,
    hemisphere_foot,
    rft_foot_wrenches,
    rotmat_from_quat_wxyz,
)
from lunarexp.contact.rft3d import (
    C1,
    C2,
    C3,
    RFTParams,
    _unit_stress3d_numpy,
    fitted_f,
    generic_alpha3d,
    rft3d_foot_wrenches,
    rft3d_foot_wrenches_numpy,
    xi_n_n_m3,
)
from lunarexp.contact.rft3d_kernel import rft3d_foot_wrenches_packed

from test_rft_wrench import (
    F32_REL,
    _quat_mul,
    _random_states,
    _waterline_band_height_m,
    _yaw_quat,
)

R = 0.03
FACES = mesh_faces(hemisphere_foot(R))
UP = np.array([[0.0, 0.0, 1.0]])
XI = 5.95e5  # conf/contact/rft3d.yaml
# alpha_z of a horizontal plate pushed straight down: x = (1, 1, 1), every monomial is 1, so
# alpha_z = -(f1 + f2 + f3) = -(sum of all 60 coefficients).
A_DOWN = -(C1.sum() + C2.sum() + C3.sum())


def one_foot(pos, vel, omega=(0.0, 0.0, 0.0), rot=None, xi=XI, params=None):
    """3D-RFT wrench on the hemisphere foot at pos (m), translating at vel, spinning at omega,
    rotation rot (default upright) over flat soil at z = 0."""
    rot = np.eye(3) if rot is None else rot
    return rft3d_foot_wrenches(
        *FACES,
        np.array([pos], float),
        rot[None],
        np.array([vel], float),
        np.array([omega], float),
        np.zeros((1, 3)),
        UP,
        np.array([xi]),
        RFTParams() if params is None else params,
    )


def one_face(normal, velocity, area_m2=1e-4, depth_m=0.01, xi=1.0):
    """Force on a single face of unit outward normal at the foot origin, depth_m deep,
    translated at ``velocity``."""
    return rft3d_foot_wrenches(
        np.zeros((1, 3)),
        np.array([normal], float),
        np.array([area_m2]),
        np.array([[0.0, 0.0, -depth_m]]),
        np.eye(3)[None],
        np.array([velocity], float),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        UP,
        np.array([xi]),
    )[0][0]


def test_media_scale_is_the_papers_relation_for_the_lunar_simulant():
    # 1500 kg/m^3 x 1.62 m/s^2 x (894 mu^3 - 386 mu^2 + 89 mu), mu = tan 37.5 deg = 0.76733:
    # 2430 x (403.90 - 227.27 + 68.29) = 2430 x 244.92 = 5.9516e5 N/m^3; the ends of the
    # 35-40 deg range: mu = 0.70021 -> 2430 x 179.98; mu = 0.83910 -> 2430 x 331.08.
    assert xi_n_n_m3(1500.0, 1.62, 37.5) == pytest.approx(2430 * 244.92, rel=1e-4)
    assert xi_n_n_m3(1500.0, 1.62, 35.0) == pytest.approx(2430 * 179.98, rel=1e-4)
    assert xi_n_n_m3(1500.0, 1.62, 40.0) == pytest.approx(2430 * 331.08, rel=1e-4)
    assert float(compose(["contact=rft3d"]).contact.zeta) == pytest.approx(5.9516e5, rel=1e-3)


def test_vertical_intrusion_of_a_horizontal_plate_is_the_coefficient_sum():
    a_r, a_t, a_z = generic_alpha3d(0.0, np.pi / 2, 0.0)
    assert float(a_z) == pytest.approx(A_DOWN, abs=1e-12)
    assert A_DOWN == pytest.approx(0.87574, abs=1e-5)
    assert abs(float(a_r)) < 1e-12 and float(a_t) == 0.0
    force = one_face([0.0, 0.0, -1.0], [0.0, 0.0, -0.2])
    np.testing.assert_allclose(force, [0.0, 0.0, A_DOWN * 0.01 * 1e-4], rtol=F32_REL, atol=1e-15)


def test_the_two_sides_of_a_vertical_element_nearly_agree():
    # A vertical element (x2 = 0) is the same plate whichever side is called n'; the fit is
    # not constrained to that symmetry (least squares), so its two readings differ a little:
    # by at most 6 % of the vertical-intrusion value, 0.048 at gamma = 0.2 (a mistyped
    # coefficient would break it).
    r, v_axes = np.array([1.0, 0.0, 0.0]), np.linspace(-1.4, 1.4, 15)
    for g in v_axes:
        v = np.array([np.cos(g), 0.0, -np.sin(g)])
        both = []
        for into in (r, -r):
            f1, f2, f3 = fitted_f(-v[2], 0.0, into @ v)
            both.append(f1 * into + f2 * v - f3 * np.array([0.0, 0.0, 1.0]))
        assert np.linalg.norm(both[0] - both[1]) < 0.06 * A_DOWN


def _in_plane_pairs(n_angles=37):
    """Unit (normal, velocity) pairs in the x-z plane with the face leading."""
    out = []
    for b in np.linspace(-np.pi, np.pi, n_angles):
        for g in np.linspace(-np.pi, np.pi, n_angles):
            n = np.array([np.sin(b), 0.0, -np.cos(b)])
            v = np.array([np.cos(g), 0.0, -np.sin(g)])
            if n @ v > 1e-3:
                out.append((n, v))
    return out


def test_in_plane_the_stress_stays_in_the_plane_as_the_reduced_angle_form():
    # Normal and motion in one vertical plane: psi = 0 or pi, alpha_theta = f1 sin b sin psi
    # = 0, so the stress has no component out of the plane, and in it it is the angle form
    # alpha_r(b, g), alpha_z(b, g) (module docstring) with r along the horizontal motion.
    for n, v in _in_plane_pairs(13):
        into = n if n[2] < 0 else -n
        if abs(v[0]) < 1e-9 or abs(into[0]) < 1e-12:
            continue  # no horizontal motion, or a horizontal element: r is not the x axis
        r_sign = np.sign(v[0])
        beta = np.arccos(-into[2])
        psi = 0.0 if into[0] * r_sign > 0 else np.pi
        gamma = np.arctan2(-v[2], abs(v[0]))
        a_r, _, a_z = generic_alpha3d(beta, gamma, psi)
        expected = np.array([r_sign * a_r, 0.0, a_z]) * 0.01 * 1e-4
        got = one_face(n, 0.3 * v)
        assert got[1] == 0.0
        np.testing.assert_allclose(got, expected, atol=1e-6 * np.linalg.norm(expected) + 1e-18)


def test_in_plane_3d_rft_follows_lis_planar_fit_to_a_sixth_of_the_intrusion_stress():
    # Both fits normalised by their own vertical-intrusion value (Li: 1, 3D-RFT: 0.875).
    # They are fits to different data (Li: experiments in poppy seeds, a 9-term Fourier
    # series; 3D-RFT: continuum simulations under symmetry constraints, cubics shared by
    # all 3D orientations), so they agree in kind, not to rounding: over leading in-plane
    # (normal, motion) pairs the rms difference is 0.16 of the intrusion value (the rms
    # stress itself is 0.43); the largest differences are a vertical plate's drag (0.22
    # against Li's 0.37) and plates pulled up.
    s = np.array([0.0, 0.0, 1.0])
    diff = [
        np.linalg.norm(
            _unit_stress3d_numpy(n, v, s, 1e-6) / A_DOWN - _unit_stress_numpy(n, v, s, 1e-6)
        )
        for n, v in _in_plane_pairs()
    ]
    assert np.sqrt(np.mean(np.square(diff))) < 0.18
    # Li's hand-checked leading entries: pushed down it lifts, pulled up it holds down, a
    # vertical plate's drag opposes the motion.
    down = _unit_stress3d_numpy(np.array([0.0, 0, -1]), np.array([0.0, 0, -1]), s, 1e-6)
    up = _unit_stress3d_numpy(np.array([0.0, 0, 1]), np.array([0.0, 0, 1]), s, 1e-6)
    drag = _unit_stress3d_numpy(np.array([1.0, 0, 0]), np.array([1.0, 0, 0]), s, 1e-6)
    assert down[2] > 0 and up[2] < 0 and drag[0] < 0


def test_a_face_turned_out_of_the_plane_of_motion_gets_the_side_stress_f1_n_theta():
    # Face normal n = (0.6, 0.48, -0.64) (soil-facing, n' = n), moving along +x: the local
    # frame is r = x, theta = z x r = y, so the side stress is alpha_theta = f1 n'_y with f1
    # at x = (0, 0.64, n . v = 0.6). Li's planar model gives no side force at all.
    n = np.array([0.6, 0.48, -0.64])
    f1, _, _ = fitted_f(0.0, 0.64, 0.6)
    got = one_face(n, [0.2, 0.0, 0.0])
    assert got[1] == pytest.approx(f1 * 0.48 * 0.01 * 1e-4, rel=F32_REL)
    planar = rft_foot_wrenches(
        np.zeros((1, 3)),
        n[None],
        np.array([1e-4]),
        np.array([[0.0, 0.0, -0.01]]),
        np.eye(3)[None],
        np.array([[0.2, 0.0, 0.0]]),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        UP,
        np.ones(1),
    )[0][0]
    assert planar[1] == 0.0 and got[1] != 0.0


def test_force_is_exactly_zero_above_the_soil():
    for z in (R + 1e-6, 0.001, 0.5):
        force, torque, depth = one_foot([0.1, -0.2, z + R], [0.3, 0.0, -1.0], [1.0, 2.0, 3.0])
        assert np.all(force == 0.0) and np.all(torque == 0.0) and depth[0] == 0.0


def test_generic_stress_dissipates_on_leading_elements():
    # alpha . v <= 0 means the soil takes work from a moving face. The fit, unconstrained,
    # gives a small positive power only at a few near-grazing orientations: at most 1 % of
    # the vertical-intrusion value over 100k random leading (normal, motion) pairs.
    rng = np.random.default_rng(0)
    n = rng.normal(size=(100_000, 3))
    v = rng.normal(size=(100_000, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    lead = np.sum(n * v, axis=1) > 1e-6
    s = np.broadcast_to([0.0, 0.0, 1.0], n.shape)
    power = np.sum(_unit_stress3d_numpy(n, v, s, 1e-6) * v, axis=1)[lead]
    assert power.max() < 0.01 * A_DOWN
    assert np.mean(power < 0.0) > 0.99


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_foot_force_opposes_its_translation(seed):
    rng = np.random.default_rng(seed)
    for _ in range(20):
        v = rng.normal(size=3)
        v *= 0.3 / np.linalg.norm(v)
        rot = rotmat_from_quat_wxyz(rng.normal(size=4))
        force, _, depth = one_foot([0.0, 0.0, rng.uniform(-0.02, 0.02)], v, rot=rot)
        if np.linalg.norm(force) > 1e-9:
            assert force @ v < 0.0


def test_wrench_rotates_with_the_foot_under_yaw():
    rng = np.random.default_rng(3)
    for _ in range(5):
        pos = np.array([*rng.normal(size=2) * 0.1, rng.uniform(-0.01, 0.01)])
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        v, w = rng.normal(size=3) * 0.3, rng.normal(size=3) * 2
        force, torque, _ = one_foot(pos, v, w, rotmat_from_quat_wxyz(quat))
        assert np.linalg.norm(force) > 0
        for psi in (0.7, -2.1, np.pi):
            rz = rotmat_from_quat_wxyz(_yaw_quat(psi))
            f2, t2, _ = one_foot(
                rz @ pos, rz @ v, rz @ w, rotmat_from_quat_wxyz(_quat_mul(_yaw_quat(psi), quat))
            )
            np.testing.assert_allclose(f2[0], rz @ force[0], atol=F32_REL * np.linalg.norm(force))
            np.testing.assert_allclose(
                t2[0], rz @ torque[0], atol=F32_REL * np.linalg.norm(force) * R
            )


def vertical_stress(u):
    """The model's own vertical stress on a dome face at polar angle t (u = cos t) pushed
    straight down: n' = n = (sin t cos p, sin t sin p, -u), v = -z, so x = (1, u, u) and
    alpha_z = f1 (-u) + f2 (-1) - f3."""
    f1, f2, f3 = fitted_f(1.0, u, u)
    return -(u * f1 + f2 + f3)


def cap_lift_n(xi, depth_m, layer_m=np.inf):
    """F = xi 2 pi R^2 int_{u0}^1 min(d - R + R u, layer) alpha_z(u) du, u0 = max(1 - d/R,
    0): the horizontal stresses cancel by symmetry. Gauss-Legendre, 12 points (alpha_z is a
    polynomial of degree 4 in u, the integrand of degree 5: exact without the clip)."""
    u0 = max(1.0 - depth_m / R, 0.0)
    x, w = np.polynomial.legendre.leggauss(12)
    u = u0 + (1.0 - u0) * (x + 1.0) / 2.0
    local = np.minimum(depth_m - R + R * u, layer_m)
    return xi * 2 * np.pi * R**2 * (1.0 - u0) / 2.0 * np.sum(w * local * vertical_stress(u))


@pytest.mark.parametrize("depth_over_r", [0.25, 0.5, 0.75, 1.0, 1.3])
@pytest.mark.parametrize("speed_m_s", [0.001, 0.2])
def test_vertical_lift_matches_the_cap_integral_of_the_models_own_stress(depth_over_r, speed_m_s):
    d = depth_over_r * R
    force, _, _ = one_foot([0.0, 0.0, R - d], [0.0, 0.0, -speed_m_s])
    # The quadrature error bound of Li's model (test_rft_wrench): the band the surface cuts,
    # (h/d)^2 / 4 on average and at most twice that, and the inscribed mesh's area deficit.
    # (That test also caps it at 6 %; at d = R/4, where the bound is 14 %, 3D-RFT's steeper
    # stress near the waterline puts this mesh 6.1 % low.)
    h = _waterline_band_height_m(d)
    tol = 0.5 * (h / d) ** 2 + 0.015
    assert force[0, 2] == pytest.approx(cap_lift_n(XI, d), rel=tol)
    assert np.hypot(*force[0, :2]) < F32_REL * force[0, 2]


def test_depth_beyond_the_soil_layer_is_clipped():
    # Rim 6 cm down in a 5 cm layer: every face sees depth 0.05 m.
    params = RFTParams(soil_depth_m=0.05)
    f6, _, _ = one_foot([0.0, 0.0, -0.06], [0.0, 0.0, -0.1], params=params)
    f10, _, _ = one_foot([0.0, 0.0, -0.10], [0.0, 0.0, -0.1], params=params)
    assert f6[0, 2] == pytest.approx(cap_lift_n(XI, 0.09, layer_m=0.05), rel=0.015)
    np.testing.assert_array_equal(f6, f10)


def test_force_cap_scales_the_whole_wrench():
    args = ([0.0, 0.0, R - 0.03], [0.4, 0.1, -0.1], [0.5, -1.0, 2.0])
    free_f, free_t, _ = one_foot(*args, xi=2e7, params=RFTParams(max_force_n=np.inf))
    cap_f, cap_t, _ = one_foot(*args, xi=2e7)
    scale = 218.7 / np.linalg.norm(free_f)
    assert scale < 1
    np.testing.assert_allclose(cap_f, scale * free_f, rtol=1e-12)
    np.testing.assert_allclose(cap_t, scale * free_t, rtol=1e-12)


def _assert_wrenches_agree(got, ref):
    scale = np.linalg.norm(ref[0], axis=1, keepdims=True)
    assert np.all(np.abs(got[0] - ref[0]) <= F32_REL * scale)
    assert np.all(np.abs(got[1] - ref[1]) <= F32_REL * scale * R)
    np.testing.assert_allclose(got[2], ref[2], atol=1e-8)


def test_kernel_matches_the_angle_form_numpy_reference_on_random_states():
    # The kernel uses the vector form f1 n' + f2 v - f3 s in the foot frame in float32; the
    # reference the angles (beta, gamma, psi) in the world frame in float64.
    state = _random_states(48, np.random.default_rng(4))
    got = rft3d_foot_wrenches(*FACES, *state, RFTParams(max_force_n=np.inf))
    assert np.count_nonzero(got[2]) > 24
    _assert_wrenches_agree(
        got, rft3d_foot_wrenches_numpy(*FACES, *state, RFTParams(max_force_n=np.inf))
    )
    _assert_wrenches_agree(
        rft3d_foot_wrenches(*FACES, *state), rft3d_foot_wrenches_numpy(*FACES, *state)
    )


def test_normal_probe_is_3d_rft_for_a_translation_along_the_soil_normal():
    pos, rot, v, w, point, normal, xi = _random_states(48, np.random.default_rng(8))
    sign = np.resize([1.0, -1.0, 0.0], 48)
    probe = np.zeros((48, 3))
    got = rft3d_foot_wrenches(
        *FACES, pos, rot, v, w, point, normal, xi, normal_sign=sign, normal_force_out=probe
    )
    ref = rft3d_foot_wrenches_numpy(
        *FACES, pos, rot, -sign[:, None] * normal, np.zeros((48, 3)), point, normal, xi
    )[0]
    assert np.count_nonzero(probe[:, 0]) > 16 and np.all(probe[sign == 0.0] == 0.0)
    assert np.all(np.abs(probe - ref) <= F32_REL * np.linalg.norm(ref, axis=1, keepdims=True))
    for a, b in zip(
        got, rft3d_foot_wrenches(*FACES, pos, rot, v, w, point, normal, xi), strict=True
    ):
        assert np.array_equal(a, b)


def test_kernel_gives_identical_results_with_one_thread():
    state = _random_states(64, np.random.default_rng(5))
    many = [a.copy() for a in rft3d_foot_wrenches(*FACES, *state)]
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = rft3d_foot_wrenches(*FACES, *state)
    finally:
        numba.set_num_threads(threads)
    for a, b in zip(many, one, strict=True):
        assert np.array_equal(a, b)


@pytest.mark.parametrize(
    "tilt_deg, v0",
    [
        (0.0, (0.0, 0.0, 0.0)),
        (20.0, (0.0, 0.0, 0.0)),
        (0.0, (0.4, 0.2, 0.0)),
        (20.0, (0.3, -0.3, 0.0)),
    ],
)
def test_dropped_foot_never_gains_mechanical_energy(tilt_deg, v0):
    # As for Li's model (test_rft_mujoco), with the rest state on 3D-RFT's yield forces.
    dt = 1 / 800
    trace = drop(
        XI,
        dt,
        seconds=2.0,
        height_m=0.05,
        v0=v0,
        tilt_deg=tilt_deg,
        kernel=rft3d_foot_wrenches_packed,
    )
    energy = trace[:, 2]
    v_impact = np.sqrt(2 * G_MOON * 0.05 + np.dot(v0, v0))
    tol = 0.5 * dt * trace[:, 1].max() * v_impact
    assert energy.max() <= energy[0] + tol
    assert energy[-1] < energy[0] - 0.5 * MASS_KG * G_MOON * 0.05


def plastic_resting_depth_m(xi):
    """Released at the surface on rigid-plastic soil the foot stops where the soil's work
    has taken the fall's energy, int_0^d F(x) dx = W d (the lift F is the cap integral at
    any speed, and the grains do not push back), then its stick spring unloads from F(d) to
    W: it rises by (F(d) - W) / k (the derivation of test_rft_mujoco, on 3D-RFT's lift)."""
    weight = MASS_KG * G_MOON

    def excess_j(d):
        x = np.linspace(0.0, d, 801)
        return np.trapezoid([cap_lift_n(xi, xx) for xx in x], x) - weight * d

    lo, hi = 0.0, 0.2
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess_j(mid) < 0.0 else (lo, mid)
    stop = 0.5 * (lo + hi)
    return stop - (cap_lift_n(xi, stop) - weight) / RFTParams().stick_stiffness_n_m


def test_foot_released_at_the_surface_rests_at_the_plastic_depth():
    # Static depth (cap lift = weight 5.47 N): 10.4 mm (conf/contact/rft3d.yaml); the
    # plastic stop is deeper, 17.9 mm. Tolerance as for Li's model at this depth: 10 %.
    weight = MASS_KG * G_MOON
    assert cap_lift_n(XI, 0.0104) == pytest.approx(weight, rel=0.01)
    expected = plastic_resting_depth_m(XI)
    assert 1.5 * 0.0104 < expected < 1.9 * 0.0104
    trace = drop(XI, 1 / 800, seconds=3.0, kernel=rft3d_foot_wrenches_packed)
    final = trace[-200:, 0]
    assert np.ptp(final) < 0.01 * expected
    assert final.mean() == pytest.approx(expected, rel=0.10)
    assert trace[-1, 1] == pytest.approx(weight, rel=0.01)
