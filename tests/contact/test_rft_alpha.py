"""Li, Zhang & Goldman 2013 generic coefficients: hand-checked values of the generic fit,
symmetries."""

import numpy as np
import pytest

from lunarexp.contact.rft import generic_alpha

PI = np.pi

# Hand-checkable values of the generic fit (zeta = 1), worked by hand from
# alpha_z = A00 + A10 cos2b + B01 sin g + B11 sin(2b+g) + B-11 sin(g-2b) and
# alpha_x = C01 cos g + C11 cos(2b+g) + C-11 cos(g-2b) + D10 sin 2b, e.g.
# (0, pi/2): 0.206 + 0.169 + 0.358 + 0.212 + 0.055 = 1.000.
TABLE = [
    # beta, gamma, alpha_z, alpha_x
    (0.0, +PI / 2, 1.000, 0.000),
    (0.0, -PI / 2, -0.250, 0.000),
    (0.0, 0.0, 0.375, 0.136),
    (PI / 2, 0.0, 0.037, 0.370),
    (PI / 4, 0.0, 0.363, 0.341),
    (-PI / 4, 0.0, 0.049, 0.165),
]


@pytest.mark.parametrize("beta, gamma, alpha_z, alpha_x", TABLE)
def test_generic_alpha_reproduces_the_hand_checked_table(beta, gamma, alpha_z, alpha_x):
    got_x, got_z = generic_alpha(beta, gamma)
    assert round(float(got_z), 3) == pytest.approx(alpha_z, abs=1e-12)
    assert round(float(got_x), 3) == pytest.approx(alpha_x, abs=1e-12)


def test_vertical_intrusion_coefficient_is_0564_plus_0436_cos2beta():
    # alpha_z(beta, pi/2) = (A00 + B01) + (A10 + B11 + B-11) cos 2 beta.
    beta = np.linspace(-PI / 2, PI / 2, 41)
    _, alpha_z = generic_alpha(beta, PI / 2)
    np.testing.assert_allclose(alpha_z, 0.564 + 0.436 * np.cos(2 * beta), atol=1e-12)


def test_generic_alpha_is_pi_periodic_in_beta():
    rng = np.random.default_rng(1)
    beta, gamma = rng.uniform(-PI, PI, 200), rng.uniform(-PI, PI, 200)
    for k in (-2, 1, 3):
        np.testing.assert_allclose(
            generic_alpha(beta + k * PI, gamma), generic_alpha(beta, gamma), atol=1e-12
        )


def test_generic_alpha_mirror_flips_alpha_x_only():
    # Li's mirror x -> -x: (beta, gamma) -> (-beta, pi - gamma), alpha_x -> -alpha_x.
    rng = np.random.default_rng(2)
    beta, gamma = rng.uniform(-PI / 2, PI / 2, 200), rng.uniform(-PI / 2, PI / 2, 200)
    ax, az = generic_alpha(beta, gamma)
    for g_mirror in (PI - gamma, -PI - gamma):
        mx, mz = generic_alpha(-beta, g_mirror)
        np.testing.assert_allclose(mz, az, atol=1e-12)
        np.testing.assert_allclose(mx, -ax, atol=1e-12)


def test_generic_alpha_broadcasts():
    ax, az = generic_alpha(np.zeros((3, 1)), np.zeros((1, 4)))
    assert ax.shape == az.shape == (3, 4)
