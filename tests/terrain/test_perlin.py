"""Perlin noise: determinism, normalisation, and a derived gradient bound (perlin.py)."""

import numpy as np

from lunarexp.terrain.perlin import GRADIENT_BOUND_PER_OCTAVE, perlin_heightmap, perlin_noise


def test_heightmap_is_deterministic_by_seed():
    a = perlin_heightmap(60, 40, 0.1, 1.5, 3, np.random.default_rng(7))
    b = perlin_heightmap(60, 40, 0.1, 1.5, 3, np.random.default_rng(7))
    c = perlin_heightmap(60, 40, 0.1, 1.5, 3, np.random.default_rng(8))
    assert a.shape == (40, 60)
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 0.1


def test_heightmap_has_zero_mean_and_unit_peak_to_peak():
    h = perlin_heightmap(121, 81, 0.1, 3.0, 2, np.random.default_rng(0))
    assert abs(h.mean()) < 1e-12
    assert np.ptp(h) == 1.0 or abs(np.ptp(h) - 1.0) < 1e-12


def test_heightmap_is_the_raw_noise_on_the_grid_normalised():
    # Element [j, i] is the noise at (i, j) * resolution, minus its mean, over its range.
    nx, ny, res = 50, 30, 0.2
    h = perlin_heightmap(nx, ny, res, 2.0, 2, np.random.default_rng(3))
    x = np.arange(nx) * res
    y = np.arange(ny) * res
    raw = perlin_noise(x[None, :], y[:, None], 2.0, 2, np.random.default_rng(3))
    np.testing.assert_allclose(h, (raw - raw.mean()) / np.ptp(raw), atol=1e-12)


def test_raw_noise_gradient_is_bounded_even_across_lattice_lines():
    # Mean value theorem: a finite difference never exceeds the derived gradient bound
    # octaves * (2 * 15/8 * sqrt(2) + 1) / wavelength; a cliff at a lattice line would give
    # a finite difference growing like 1/step, far above it at step 1e-4 wavelengths.
    wavelength, octaves = 3.0, 3
    bound = octaves * (2 * 15 / 8 * np.sqrt(2) + 1) / wavelength
    assert abs(GRADIENT_BOUND_PER_OCTAVE * octaves / wavelength - bound) < 1e-12
    step = 1e-4 * wavelength
    x = np.arange(0.0, 4 * wavelength, step)
    y = np.linspace(0.0, 2 * wavelength, 9)
    n = perlin_noise(x[None, :], y[:, None], wavelength, octaves, np.random.default_rng(1))
    assert np.abs(np.diff(n, axis=1)).max() / step <= bound
    n = perlin_noise(y[:, None], x[None, :], wavelength, octaves, np.random.default_rng(2))
    assert np.abs(np.diff(n, axis=1)).max() / step <= bound


def test_heightmap_slope_is_bounded_by_wavelength():
    # The normalised map is raw / ptp(raw): its slope is at most bound / ptp(raw) per metre.
    nx, ny, res, wavelength, octaves = 241, 241, 0.1, 3.0, 2
    h = perlin_heightmap(nx, ny, res, wavelength, octaves, np.random.default_rng(5))
    x = np.arange(nx) * res
    raw = perlin_noise(x[None, :], x[:, None], wavelength, octaves, np.random.default_rng(5))
    bound = octaves * GRADIENT_BOUND_PER_OCTAVE / wavelength / np.ptp(raw)
    slope = max(np.abs(np.diff(h, axis=0)).max(), np.abs(np.diff(h, axis=1)).max()) / res
    assert slope <= bound
    # Peak-to-peak 1 is climbed along a grid path of at most 2 * 24 m, so some step is at
    # least that steep: the map is not degenerate.
    assert slope >= 1.0 / (2 * (nx - 1) * res)
