"""2-D gradient (Perlin) noise, written here so that no external noise library is needed.

Each octave ``k`` (0-based) is gradient noise on a square lattice of spacing
``wavelength_m / 2**k`` with amplitude ``0.5**k``: random unit gradient vectors sit on the
lattice points, each corner contributes ``g . (p - corner)`` (in lattice units) and the four
contributions are blended with the quintic fade ``f(t) = 6t^5 - 15t^4 + 10t^3``, whose first
and second derivatives vanish at the lattice lines, so the field is C2 everywhere.

Gradient bound (used by the tests): in lattice units one octave has
``|dn/du| <= 2 max|f'| sqrt(2) + 1 = 2 (15/8) sqrt(2) + 1`` (the fade weights of the two
corner columns have derivatives +-f'(u) and sum to one over the rows; ``|g . d| <= |d| <= sqrt(2)``
and ``|g_x| <= 1``). Octave ``k`` has ``2**k`` lattice units per wavelength and amplitude
``0.5**k``, so every octave adds at most ``GRADIENT_BOUND_PER_OCTAVE / wavelength_m`` per metre.
"""

from __future__ import annotations

import numpy as np

#: Upper bound of |d noise / d x| of one octave, per lattice unit (derivation above).
GRADIENT_BOUND_PER_OCTAVE: float = 2.0 * (15.0 / 8.0) * np.sqrt(2.0) + 1.0


def quintic_fade(t: np.ndarray) -> np.ndarray:
    """Quintic fade 6t^5 - 15t^4 + 10t^3 on [0, 1]."""
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0)


def perlin_noise(
    x_m: np.ndarray,
    y_m: np.ndarray,
    wavelength_m: float,
    octaves: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """Raw (unnormalised) multi-octave gradient noise at points (x_m, y_m).

    Shapes broadcast; the result has the broadcast shape. Coordinates are in metres in any
    planar frame. The lattices cover the bounding box of the given points; their gradients
    and a random sub-lattice offset per octave are drawn from ``rng`` (so the same ``rng``
    state and the same points give the same field). Per metre, the gradient magnitude of each
    component is at most ``octaves * GRADIENT_BOUND_PER_OCTAVE / wavelength_m``.
    """
    if not wavelength_m > 0.0:
        raise ValueError(f"wavelength_m must be > 0, got {wavelength_m}")
    if int(octaves) < 1:
        raise ValueError(f"octaves must be >= 1, got {octaves}")
    x_m, y_m = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
    total = np.zeros(x_m.shape)
    if x_m.size == 0:
        return total
    for k in range(int(octaves)):
        spacing_m = wavelength_m / 2.0**k
        offset = rng.uniform(0.0, 1.0, size=2)
        u = x_m / spacing_m + offset[0]
        v = y_m / spacing_m + offset[1]
        u0 = np.floor(u)
        v0 = np.floor(v)
        umin, vmin = u0.min(), v0.min()
        ncol = int(u0.max() - umin) + 2
        nrow = int(v0.max() - vmin) + 2
        angle = rng.uniform(0.0, 2.0 * np.pi, size=(nrow, ncol))
        grad_u, grad_v = np.cos(angle), np.sin(angle)
        iu = (u0 - umin).astype(np.intp)
        iv = (v0 - vmin).astype(np.intp)
        du = u - u0
        dv = v - v0

        # corner() is called only below, in this octave's iteration: no late binding.
        def corner(di: int, dj: int) -> np.ndarray:
            return grad_u[iv + dj, iu + di] * (du - di) + grad_v[iv + dj, iu + di] * (dv - dj)  # noqa: B023

        fu, fv = quintic_fade(du), quintic_fade(dv)
        bottom = corner(0, 0) + fu * (corner(1, 0) - corner(0, 0))
        top = corner(0, 1) + fu * (corner(1, 1) - corner(0, 1))
        total += 0.5**k * (bottom + fv * (top - bottom))
    return total


def perlin_heightmap(
    nx: int,
    ny: int,
    resolution_m: float,
    wavelength_m: float,
    octaves: int,
    rng: np.random.Generator,
) -> np.ndarray:
    """Unit noise field on an (ny, nx) grid of spacing ``resolution_m``: zero mean, peak-to-peak 1.

    Element ``[j, i]`` is the noise at ``(x, y) = (i, j) * resolution_m`` (row index = y, as in
    a MuJoCo heightfield). It is ``perlin_noise`` on those points minus its mean, divided by its
    peak-to-peak range, so values lie in an interval of length 1 around 0.
    """
    if nx < 1 or ny < 1:
        raise ValueError(f"nx and ny must be >= 1, got {nx}, {ny}")
    if not resolution_m > 0.0:
        raise ValueError(f"resolution_m must be > 0, got {resolution_m}")
    x_m = np.arange(nx) * resolution_m
    y_m = np.arange(ny) * resolution_m
    raw = perlin_noise(x_m[None, :], y_m[:, None], wavelength_m, octaves, rng)
    raw -= raw.mean()
    ptp = float(np.ptp(raw))
    if ptp == 0.0:
        return raw
    return raw / ptp
