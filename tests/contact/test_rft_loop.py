"""The loop both granular kernels share, driven by a third, hand-made model: what it sums
(k = scale |s_z| min(depth, soil depth) dA times the model's stress, over wet faces), the
faces it hands to the normal probe, and that it works for any model's per-face functions."""

import numpy as np
import pytest
from numba import njit

from lunarexp.contact.foot_mesh import hemisphere_foot, mesh_faces
from lunarexp.contact.rft_kernel import RFTParams
from lunarexp.contact.rft_loop import build_foot_kernel, call_foot_kernel, pack_faces

from test_rft_wrench import _waterline_band_height_m

R = 0.03
FACES = pack_faces(*mesh_faces(hemisphere_foot(R)))
SCALE_N_M3 = 1e6


@njit(inline="always")
def _pressure_stress(lead_min, n0, n1, n2, u0, u1, u2, s0, s1, s2, n_s):
    # Unit stress along the soil normal on every face, whatever its motion.
    return s0, s1, s2, True


@njit(inline="always")
def _probe_setup(sign):
    return (sign,)


@njit(inline="always")
def _probe_force(kn, probe, n0, n1, n2, s0, s1, s2, n_s):
    return kn * s0, kn * s1, kn * s2


PRESSURE_KERNEL = build_foot_kernel(_pressure_stress, _probe_setup, _probe_force)


def cap_depth_integral_m3(depth_m):
    """Integral of the depth below the surface over the part of a hemisphere (dome down,
    radius R, lowest point depth_m deep, depth_m <= R) below it: at polar angle t from the
    bottom pole the surface lies (d - R) + R cos t above, dA = R^2 sin t dt dp, so with
    u = cos t from u0 = 1 - d/R to 1 it is 2 pi R^2 [a (1 - u0) + R (1 - u0^2) / 2],
    a = d - R."""
    u0, a = 1.0 - depth_m / R, depth_m - R
    return 2 * np.pi * R**2 * (a * (1 - u0) + R * (1 - u0**2) / 2)


def _upright_foot(depth_m, sign):
    pos = np.array([[0.0, 0.0, R - depth_m]])
    one = np.zeros((1, 3))
    probe = np.zeros((1, 3))
    force, torque, _ = call_foot_kernel(
        PRESSURE_KERNEL,
        FACES,
        pos,
        np.eye(3)[None],
        one,
        one,
        one,
        np.array([[0, 0, 1.0]]),
        "scale_n_m3",
        SCALE_N_M3,
        RFTParams(max_force_n=np.inf),
        normal_sign=np.array([sign]),
        normal_force_out=probe,
    )
    return force[0], torque[0], probe[0]


@pytest.mark.parametrize("depth_over_r", [0.25, 0.5, 0.75, 1.0])
def test_the_loop_sums_k_times_the_model_stress_over_the_wet_faces(depth_over_r):
    d = depth_over_r * R
    force, torque, _ = _upright_foot(d, 0.0)
    expected = SCALE_N_M3 * cap_depth_integral_m3(d)
    # Centroid quadrature and the inscribed mesh, as for Li's lift (test_rft_wrench).
    tol = 0.5 * (_waterline_band_height_m(d) / d) ** 2 + 0.015
    assert force[2] == pytest.approx(expected, rel=min(tol, 0.06))
    assert np.all(np.abs(force[:2]) < 5e-5 * force[2])
    # Every face's force lies along the vertical: torques about the axis cancel in pairs.
    assert np.all(np.abs(torque) < 5e-5 * force[2] * R)


def test_the_probe_gets_the_faces_that_lead_for_its_direction():
    d = 0.5 * R
    force, _, pressing = _upright_foot(d, 1.0)
    # Pressing in, every wet face of the dome (all face down) leads: the probe's sum is the
    # model's over the same faces.
    np.testing.assert_allclose(pressing, force, rtol=1e-6)
    # Pulling out, no face below the surface faces up; sign 0 probes nothing.
    assert np.all(_upright_foot(d, -1.0)[2] == 0.0)
    assert np.all(_upright_foot(d, 0.0)[2] == 0.0)
