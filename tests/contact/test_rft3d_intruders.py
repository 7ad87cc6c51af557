"""3D-RFT on simple intruders built here (thin square plates), against its special cases
reduced by hand: a plate moving in its own vertical plane gets the planar response times
its area and centroid depth, a vertical plate dragged out of its plane gets the cubics of
x3 alone, and mirroring a plate about the plane of motion flips only its side force."""

import numpy as np
import pytest

from lunarexp.contact.rft import generic_alpha, rft_foot_wrenches
from lunarexp.contact.rft3d import C1, C2, C3, RFTParams, generic_alpha3d, rft3d_foot_wrenches

from test_rft_wrench import F32_REL

XI = 1.0e4  # N/m^3: keeps these small plates far below the force cap
SIDE_M = 0.02
DEPTH_M = 0.03  # of the plate's centre: the whole plate stays wet and above the layer's floor
UP = np.array([[0.0, 0.0, 1.0]])
# Index of the monomials 1, x3, x3^2, x3^3 in the paper's table order (1, x1, x2, x3, x1^2,
# x2^2, x3^2, x1 x2, x2 x3, x3 x1, x1^3, x2^3, x3^3, ...): written out here, not taken from
# the code's MONOMIALS, so that the ordering is checked too.
X3_ONLY = (0, 3, 6, 12)


def thin_plate(normal, n_side=8, side_m=SIDE_M):
    """Faces (centroid, outward normal, area) of a thin square plate centred at the origin:
    n_side^2 equal squares on each of its two sides, normals +normal and -normal."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    helper = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    s = (np.arange(n_side) + 0.5) / n_side * side_m - side_m / 2
    grid = (s[:, None, None] * e1 + s[None, :, None] * e2).reshape(-1, 3)
    centroids = np.concatenate([grid, grid])
    normals = np.concatenate([np.tile(normal, (len(grid), 1)), np.tile(-normal, (len(grid), 1))])
    return centroids, normals, np.full(len(centroids), (side_m / n_side) ** 2)


def plate_force(faces, velocity, kernel=rft3d_foot_wrenches, scale=XI):
    """Force (N) on the plate ``faces`` with its centre DEPTH_M below flat soil at z = 0,
    translating at ``velocity`` (m/s), upright (body frame = world frame)."""
    return kernel(
        *faces,
        np.array([[0.0, 0.0, -DEPTH_M]]),
        np.eye(3)[None],
        np.array([velocity], float),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        UP,
        np.array([scale]),
        RFTParams(max_force_n=np.inf),
    )[0][0]


def x3_cubics(x3):
    """(f1, f2, f3) at x1 = x2 = 0 (a vertical element moving horizontally): only the
    monomials of x3 alone survive."""
    return tuple(sum(c[k] * x3**p for p, k in enumerate(X3_ONLY)) for c in (C1, C2, C3))


@pytest.mark.parametrize(
    "beta_deg, gamma_deg",
    [
        (0.0, 90.0),
        (0.0, 30.0),
        (30.0, 0.0),
        (45.0, 60.0),
        (60.0, -20.0),
        (-30.0, 45.0),
        (-60.0, 80.0),
    ],
)
def test_a_plate_moving_in_its_vertical_plane_gets_the_planar_stress_on_area_times_depth(
    beta_deg, gamma_deg
):
    # The soil-facing normal n' = (sin b, 0, -cos b) and the motion v = (cos g, 0, -sin g)
    # share the x-z plane (psi = 0 for b > 0, pi for b < 0): the stress is the planar one,
    # alpha_r along x and alpha_z along z, uniform over the plate, and depth is linear over
    # it, so the sum over its wet leading side is xi alpha A d_centre exactly (the trailing
    # side carries nothing). At (0, 90 deg) alpha_z is minus the sum of the 60 coefficients.
    b, g = np.deg2rad(beta_deg), np.deg2rad(gamma_deg)
    faces = thin_plate([np.sin(b), 0.0, -np.cos(b)])
    velocity = 0.1 * np.array([np.cos(g), 0.0, -np.sin(g)])
    a_r, a_t, a_z = generic_alpha3d(abs(b), g, 0.0 if b >= 0 else np.pi)
    expected = XI * SIDE_M**2 * DEPTH_M * np.array([float(a_r), 0.0, float(a_z)])
    got = plate_force(faces, velocity)
    assert float(a_t) == pytest.approx(0.0, abs=1e-12) and got[1] == 0.0
    np.testing.assert_allclose(got, expected, atol=F32_REL * np.linalg.norm(expected))
    if beta_deg == 0.0 and gamma_deg == 90.0:
        assert got[2] == pytest.approx(
            -(C1.sum() + C2.sum() + C3.sum()) * XI * SIDE_M**2 * DEPTH_M, rel=F32_REL
        )


@pytest.mark.parametrize("psi_deg", [0.0, 30.0, 60.0, 80.0])
def test_a_vertical_plate_dragged_out_of_its_plane_gets_the_x3_cubics(psi_deg):
    # Vertical plate, leading normal n = (cos p, sin p, 0) at yaw p from the horizontal motion
    # v = x. An exactly vertical element keeps its outward normal, n' = n (the paper's frame
    # at beta = 90 deg; docs/rft3d.md, "Vertical elements"), so x = (0, 0, n . v = cos p)
    # and the stress f1 n' + f2 v - f3 z is (f2 + f1 cos p, f1 sin p, -f3): a side force
    # along the leading normal's sideways part times f1, which Li's planar model cannot
    # give. Li's model sees the same plate in the plane of motion with its area projected on
    # that plane, A cos p: drag and lift both fall as cos p and the side force is zero.
    p = np.deg2rad(psi_deg)
    faces = thin_plate([np.cos(p), np.sin(p), 0.0])
    f1, f2, f3 = x3_cubics(np.cos(p))
    expected = XI * SIDE_M**2 * DEPTH_M * np.array([f2 + f1 * np.cos(p), f1 * np.sin(p), -f3])
    got = plate_force(faces, [0.1, 0.0, 0.0])
    np.testing.assert_allclose(got, expected, atol=F32_REL * np.linalg.norm(expected))
    assert got[0] < 0.0 and got[2] > 0.0  # drag opposes the motion; the plate is lifted
    li_x, li_z = generic_alpha(np.pi / 2, 0.0)
    li = plate_force(faces, [0.1, 0.0, 0.0], kernel=rft_foot_wrenches, scale=1.0)
    np.testing.assert_allclose(
        li,
        SIDE_M**2 * DEPTH_M * np.cos(p) * np.array([-li_x, 0.0, li_z]),
        atol=F32_REL * SIDE_M**2 * DEPTH_M,
    )


@pytest.mark.parametrize(
    "beta_deg, psi_deg, gamma_deg", [(50.0, 35.0, 20.0), (80.0, 60.0, 0.0), (30.0, 120.0, 70.0)]
)
def test_mirroring_a_plate_about_the_plane_of_motion_flips_only_its_side_force(
    beta_deg, psi_deg, gamma_deg
):
    # Reflection y -> -y maps the plate at azimuth +p to the one at -p and leaves the motion
    # (in the x-z plane), the soil and every depth as they are. The invariants x1, x2 and
    # x3 (which holds cos p) do not change, so the reflected plate gets the reflected force:
    # the same drag and lift, the opposite side force. Independent of the coefficients.
    b, p, g = np.deg2rad([beta_deg, psi_deg, gamma_deg])
    velocity = 0.1 * np.array([np.cos(g), 0.0, -np.sin(g)])
    forces = [
        plate_force(
            thin_plate([np.sin(b) * np.cos(q), np.sin(b) * np.sin(q), -np.cos(b)]), velocity
        )
        for q in (p, -p)
    ]
    scale = np.linalg.norm(forces[0])
    assert scale > 0.0 and abs(forces[0][1]) > 0.01 * scale
    np.testing.assert_allclose(
        forces[1], forces[0] * np.array([1.0, -1.0, 1.0]), atol=F32_REL * scale
    )
