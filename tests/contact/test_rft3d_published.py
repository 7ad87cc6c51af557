"""3D-RFT against the published fit: the plate factors of Agarwal, Goldman & Kamrin's table
(PNAS 2023, SI Table S3, evaluated as in the paper's frame), the plate and triangle cases of
public solvers built on that table, the media-scale relation, and the convention this code
chooses for exactly vertical plates. Every expected number is a published value, not an
output of this code (docs/rft3d.md, "Where the coefficients come from")."""

import numpy as np
import pytest

from lunarexp.contact.rft3d import (
    RFTParams,
    _unit_stress3d_numpy,
    cap_by_surface_friction,
    generic_alpha3d,
    rft3d_foot_wrenches,
    xi_n_from_mu_n_m3,
)
from lunarexp.contact.rft3d_kernel import C1, C2, C3

from test_rft_wrench import F32_REL

UP = np.array([[0.0, 0.0, 1.0]])
S = np.array([0.0, 0.0, 1.0])

# (beta, gamma, psi) in degrees -> (alpha_x, alpha_y, alpha_z), units of xi_n per metre of
# depth, in the paper's frame: element normal n = (sin b cos p, sin b sin p, -cos b),
# motion v = (cos g, 0, -sin g), z up (alpha_z > 0 resists a downward motion).
PUBLISHED_ALPHA = [
    ((0.0, 90.0, 0.0), (0.0, 0.0, 0.87574)),  # horizontal plate pushed straight down
    ((0.0, -90.0, 0.0), (0.0, 0.0, -0.07896)),  # the same plate withdrawn straight up
    ((0.0, 0.0, 0.0), (-0.04193, 0.0, 0.11029)),  # horizontal plate sliding
    ((30.0, 90.0, 0.0), (-0.14036, 0.0, 0.92829)),
    ((45.0, 90.0, 0.0), (-0.19272, 0.0, 0.85543)),
    ((45.0, 0.0, 0.0), (-0.39077, 0.0, 0.27947)),
    ((60.0, 30.0, 60.0), (-0.38127, -0.17423, 0.37244)),
]


def _face(beta_deg, gamma_deg, psi_deg):
    b, g, p = np.deg2rad([beta_deg, gamma_deg, psi_deg])
    normal = np.array([np.sin(b) * np.cos(p), np.sin(b) * np.sin(p), -np.cos(b)])
    motion = np.array([np.cos(g), 0.0, -np.sin(g)])
    return normal, motion


def _kernel_face_force(normal, velocity, area_m2, depth_m, xi_n):
    """The kernel's force (N) on one face at the foot origin, depth_m below flat soil of
    unbounded depth, with no force cap (the published cases have neither)."""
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
        np.array([xi_n]),
        RFTParams(soil_depth_m=10.0, max_force_n=np.inf),
    )[0][0]


def test_straight_down_plate_factor_is_minus_the_published_coefficient_sum():
    # Every monomial is 1 at x = (1, 1, 1): alpha_z = -(f1 + f2 + f3) = -(sum of the table).
    assert -(C1.sum() + C2.sum() + C3.sum()) == pytest.approx(0.87574, abs=5e-6)


def test_the_disputed_table_entries_are_the_published_ones():
    # f2's coefficient of x3 x2^2 (table order entry 17) and f3's of x2 x3^2 (entry 16).
    assert C2[16] == pytest.approx(0.18519, abs=5e-6)
    assert C3[15] == pytest.approx(-0.02730, abs=5e-6)


@pytest.mark.parametrize("angles_deg, expected", PUBLISHED_ALPHA)
def test_angle_form_reproduces_the_published_plate_factors(angles_deg, expected):
    got = generic_alpha3d(*np.deg2rad(angles_deg))
    np.testing.assert_allclose(np.array(got, float), expected, atol=6e-6)


@pytest.mark.parametrize(
    "angles_deg, expected", [case for case in PUBLISHED_ALPHA if case[0] != (0.0, 0.0, 0.0)]
)
def test_kernel_on_one_leading_face_reproduces_the_published_plate_factors(angles_deg, expected):
    # The leading face of the plate: the element normal itself when the plate intrudes
    # (n . v > 0), the plate's upper side (outward normal -n) when it is withdrawn. (A
    # horizontal plate sliding has no leading face, n . v = 0, so the kernel gives it
    # nothing: the leading-face rule of docs/rft3d.md.)
    normal, motion = _face(*angles_deg)
    outward = normal if normal @ motion > 0 else -normal
    got = _kernel_face_force(outward, 0.05 * motion, 1.0, 1.0, 1.0)
    np.testing.assert_allclose(got, expected, atol=6e-6 + F32_REL * np.linalg.norm(expected))


@pytest.mark.parametrize("speed_m_s", [0.01, 0.1, 1.0])
def test_a_02_m_plate_at_01_m_depth_carries_the_published_force_at_any_speed(speed_m_s):
    # 0.2 x 0.2 m horizontal plate, 0.1 m deep, xi_n = 1e5 N/m^3: 350.296 N pushed down,
    # -31.584 N withdrawn upward (its upper side leads), independent of speed.
    down = _kernel_face_force([0.0, 0.0, -1.0], [0.0, 0.0, -speed_m_s], 0.04, 0.1, 1e5)
    up = _kernel_face_force([0.0, 0.0, 1.0], [0.0, 0.0, speed_m_s], 0.04, 0.1, 1e5)
    np.testing.assert_allclose(down, [0.0, 0.0, 350.296], atol=2e-3)
    np.testing.assert_allclose(up, [0.0, 0.0, -31.584], atol=2e-3)


def test_oblique_triangle_matches_the_published_solver_case_after_the_friction_cap():
    # Area 1.5e-4 m^2, centroid 0.1 m deep, outward normal (sqrt3/4, 3/4, -1/2), velocity
    # 0.1 (sqrt3/2, 0, -1/2) m/s, xi_n 1e5 N/m^3, surface friction 0.4: published force
    # (-0.48721, -0.35327, 0.49414) N once the tangential part is capped. The same face is
    # the (60, 30, 60 deg) plate factor, so before the cap the force is that row x xi A d.
    normal = np.array([np.sqrt(3.0) / 4.0, 0.75, -0.5])
    velocity = 0.1 * np.array([np.sqrt(3.0) / 2.0, 0.0, -0.5])
    raw = _kernel_face_force(normal, velocity, 1.5e-4, 0.1, 1e5)
    np.testing.assert_allclose(raw, np.array([-0.38127, -0.17423, 0.37244]) * 1.5, atol=2e-5)
    reference = _unit_stress3d_numpy(normal, velocity / 0.1, S, 1e-6) * 1e5 * 0.1 * 1.5e-4
    capped = cap_by_surface_friction(reference, normal, 0.4)
    np.testing.assert_allclose(capped, [-0.48721, -0.35327, 0.49414], atol=6e-6)
    # The cap keeps the normal part and leaves an uncapped force alone.
    assert capped @ normal == pytest.approx(reference @ normal, rel=1e-12)
    np.testing.assert_allclose(cap_by_surface_friction(reference, normal, 10.0), reference)


def test_media_scale_from_density_and_internal_friction():
    # rho 1600 kg/m^3, mu_int 0.4, g 9.81: xi_n = 15696 x (57.216 - 61.76 + 35.6) = 4.8745e5.
    xi = xi_n_from_mu_n_m3(1600.0, 9.81, 0.4)
    assert xi == pytest.approx(4.87e5, rel=1e-3)
    # A downward-facing patch 50 mm deep sliding sideways at 1 mm/s: 2.69 kPa normal,
    # 1.022 kPa tangential (below 0.4 x 2.69: the surface friction cap does not act).
    stress = np.array(generic_alpha3d(0.0, 0.0, 0.0), float) * xi * 0.05
    assert stress[2] == pytest.approx(2.69e3, rel=2e-3)
    assert -stress[0] == pytest.approx(1.022e3, rel=2e-3)


@pytest.mark.parametrize("psi_deg", [0.0, 40.0])
def test_an_exactly_vertical_plate_is_read_with_its_outward_normal(psi_deg):
    # Chosen convention (docs/rft3d.md, "Vertical elements"): a face with n . s = 0 keeps its
    # outward normal as the element normal, which is the paper's frame at beta = 90 deg.
    # Dragged along its normal (psi = 0) that gives the published (-0.19185, 0.07462); the
    # reflected reading would give (-0.22945, 0.08870).
    p = np.deg2rad(psi_deg)
    normal = np.array([np.cos(p), np.sin(p), 0.0])
    got = _kernel_face_force(normal, [0.1, 0.0, 0.0], 1.0, 1.0, 1.0)
    expected = np.array(generic_alpha3d(np.pi / 2, 0.0, p), float)
    np.testing.assert_allclose(got, expected, atol=6e-6)
    if psi_deg == 0.0:
        np.testing.assert_allclose(got, [-0.19185, 0.0, 0.07462], atol=6e-6)
