"""Start poses of the evaluation traversals, chosen so that each commanded path stays on the
terrain's evenly rough interior.

A traversal's command is fixed in the base frame: forward ``vx``, sideways ``vy`` (m/s) and
yaw rate ``w`` (rad/s, about world z, counter-clockwise), for ``duration_s``. Tracked
perfectly from world position p0 (m) with heading psi0 (base x from world x), the base path is

    psi(t) = psi0 + w t,    p(t) = p0 + R(psi0) [[a, -b], [b, a]] (vx, vy),
    a = sin(w t) / w,       b = (1 - cos(w t)) / w       (a = t, b = 0 for w = 0),

an arc of radius |v| / |w| (the integral of R(psi(s)) v over [0, t]).
"""

from __future__ import annotations

import numpy as np

#: Least distance (m) from a commanded path to the edge of the terrain's evenly rough interior.
EDGE_MARGIN_M: float = 1.0
#: Points on each path at which its extent is taken: between two, the arc leaves its chord by
#: at most (L / (K - 1))^2 / (8 r), under 1e-5 m for the report's 11 m paths of radius >= 4 m.
PATH_SAMPLES: int = 1001


def commanded_path_xy(
    commands: np.ndarray,
    duration_s: float,
    start_xy_m: np.ndarray,
    start_yaw_rad: np.ndarray,
    samples: int = PATH_SAMPLES,
) -> np.ndarray:
    """(N, samples, 2) world x, y (m) of the perfectly tracked path of each (N, 3) base-frame
    command (vx, vy, yaw rate) from its start (N, 2) and heading (N,), at ``samples`` times
    evenly spread over [0, duration_s] (formula in the module docstring)."""
    commands = np.asarray(commands, dtype=float)
    t = np.linspace(0.0, float(duration_s), samples)[None, :]
    w = commands[:, 2:3]
    wt = w * t
    # sin(wt) / w = t sinc(wt / pi); (1 - cos wt) / w = 2 sin^2(wt / 2) / w = w t^2 / 2 sinc^2.
    a = t * np.sinc(wt / np.pi)
    b = 0.5 * w * t * t * np.sinc(wt / (2.0 * np.pi)) ** 2
    vx, vy = commands[:, 0:1], commands[:, 1:2]
    dx_b, dy_b = a * vx - b * vy, b * vx + a * vy
    c, s = np.cos(start_yaw_rad)[:, None], np.sin(start_yaw_rad)[:, None]
    return np.stack(
        [start_xy_m[:, 0:1] + c * dx_b - s * dy_b, start_xy_m[:, 1:2] + s * dx_b + c * dy_b],
        axis=-1,
    )


def draw_start_poses(
    commands: np.ndarray, duration_s: float, half_extent_m: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Start positions (N, 2), m, and headings (N,), rad, such that every commanded path lies
    within the square |x|, |y| <= ``half_extent_m``.

    Headings are uniform on [-pi, pi); given its heading, each start is uniform over the
    positions that keep the whole path inside the square. Raises ValueError when a path is
    longer than the square allows. Draws from ``rng`` in a fixed order (headings, then
    positions), so equal commands and seeds give equal poses whatever the contact model.
    """
    n = len(commands)
    yaw = rng.uniform(-np.pi, np.pi, n)
    offsets = commanded_path_xy(commands, duration_s, np.zeros((n, 2)), yaw)
    lo = -half_extent_m - offsets.min(axis=1)
    hi = half_extent_m - offsets.max(axis=1)
    if (lo > hi).any():
        worst = int(np.argmax((lo - hi).max(axis=1)))
        raise ValueError(
            f"commanded path {worst} ({commands[worst].tolist()} for {duration_s} s) does not fit "
            f"in the {2 * half_extent_m:g} m square of the evaluation terrain"
        )
    return rng.uniform(lo, hi), yaw
