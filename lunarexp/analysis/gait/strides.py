"""Per-foot gait parameters from stance flags: duty factor, stride, swing height, slip.

Every function maps ``(..., T, F)`` stance flags (and ``(..., T, F, 3)`` positions in m
or velocities in m/s, world frame, z up, where it needs them) to one value per foot,
``(..., F)``. A *stride* runs from one touchdown of a foot to its next; a result that
needs a stride or a completed swing (lift-off to touchdown) is NaN for a foot without
one. "Horizontal" means x, y.
"""

from __future__ import annotations

import numpy as np

from lunarexp.analysis.gait.events import (
    _as_contact,
    _as_vectors,
    _check_dt,
    _per_foot,
    _swings,
    _touchdowns,
)


def duty_factor(contact: np.ndarray) -> np.ndarray:
    """Fraction of samples each foot spends in stance, (..., F)."""
    c = _as_contact(contact)
    return c.mean(axis=-2)


def stride_frequency_hz(contact: np.ndarray, dt_s: float) -> np.ndarray:
    """Touchdowns per second of each foot, Hz, (..., F).

    Computed as 1 / (mean time between successive touchdowns), i.e. (n - 1) strides over
    the time from the first to the last of n touchdowns, so a periodic gait gives its
    exact frequency whatever its phase at the start and end of the trace. NaN for a foot
    with fewer than two touchdowns.
    """
    _check_dt(dt_s)

    def per_foot(c: np.ndarray) -> float:
        td = _touchdowns(c)
        if len(td) < 2:
            return np.nan
        return (len(td) - 1) / ((td[-1] - td[0]) * dt_s)

    return _per_foot(per_foot, contact)


def stride_length_m(contact: np.ndarray, foot_pos_m: np.ndarray) -> np.ndarray:
    """Mean horizontal distance between successive touchdown points of each foot, m, (..., F).

    This is the displacement from one footfall to the next of the same foot (the usual
    stride length), not the length of the swing arc. NaN with fewer than two touchdowns.

    Args:
        contact: (..., T, F) stance flags.
        foot_pos_m: (..., T, F, 3) foot positions, world frame, m.
    """

    def per_foot(c: np.ndarray, pos: np.ndarray) -> float:
        td = _touchdowns(c)
        if len(td) < 2:
            return np.nan
        return float(np.linalg.norm(np.diff(pos[td, :2], axis=0), axis=-1).mean())

    return _per_foot(per_foot, contact, _as_vectors(foot_pos_m, contact, "foot_pos_m"))


def swing_height_m(contact: np.ndarray, foot_pos_m: np.ndarray) -> np.ndarray:
    """Mean over completed swings of (highest foot z in the swing - z at the touchdown), m.

    A completed swing runs from a lift-off to the next touchdown; the touchdown sample
    gives the reference height, so the result does not depend on terrain height (or on
    how deep a foot sinks into soft soil before the force threshold is reached).
    NaN for a foot without a completed swing.

    Args:
        contact: (..., T, F) stance flags.
        foot_pos_m: (..., T, F, 3) foot positions, world frame, m, z up.
    """
    return _mean_swing_rise_m(
        contact, _as_vectors(foot_pos_m, contact, "foot_pos_m"), np.zeros(np.shape(contact))
    )


def swing_clearance_m(
    contact: np.ndarray, foot_pos_m: np.ndarray, sinkage_m: np.ndarray | None = None
) -> np.ndarray:
    """Mean over completed swings of how high the foot's lowest point rises above the
    surface it stands on, m, (..., F): :func:`swing_height_m`'s rise less the sinkage at
    the touchdown that ends the swing.

    At a touchdown the foot's lowest point is ``sinkage`` below the soil surface, so the
    surface sits ``sinkage`` above the touchdown height and a rise of h above that height
    clears the surface by h - sinkage. On rigid ground (sinkage NaN or None: zero) it equals
    the swing height. Like the swing height it reads the surface at the touchdown point as
    the surface under the whole swing (a gentle terrain); negative when the foot never
    left the soil. NaN for a foot without a completed swing.

    Args:
        contact: (..., T, F) stance flags.
        foot_pos_m: (..., T, F, 3) foot positions, world frame, m, z up.
        sinkage_m: (..., T, F) depth of each foot's lowest point below the soil surface
            (>= 0; NaN or None on rigid ground), m.
    """
    pos = _as_vectors(foot_pos_m, contact, "foot_pos_m")
    sink = np.zeros(np.shape(contact)) if sinkage_m is None else np.asarray(sinkage_m, float)
    if sink.shape != np.shape(contact):
        raise ValueError(f"sinkage_m must match contact {np.shape(contact)}, got {sink.shape}")
    return _mean_swing_rise_m(contact, pos, np.nan_to_num(sink, nan=0.0))


def _mean_swing_rise_m(contact: np.ndarray, pos: np.ndarray, less_m: np.ndarray) -> np.ndarray:
    """(..., F) mean over completed swings of (highest z in the swing - z at the touchdown
    - ``less_m`` at the touchdown); NaN for a foot without a completed swing."""

    def per_foot(c: np.ndarray, p: np.ndarray, d: np.ndarray) -> float:
        rises = [p[lo:td, 2].max() - p[td, 2] - d[td] for lo, td in _swings(c)]
        return float(np.mean(rises)) if rises else np.nan

    return _per_foot(per_foot, contact, pos, less_m)


def slip_m_s(contact: np.ndarray, foot_motion: np.ndarray) -> np.ndarray:
    """Mean horizontal foot speed during stance, m/s, (..., F); NaN for a foot never in stance.

    Args:
        contact: (..., T, F) stance flags.
        foot_motion: either (..., T, F, 3) (or 2) foot velocities, world frame, m/s, of
            which the horizontal speed ||(vx, vy)|| is used; or (..., T, F) slip speeds,
            m/s, used as they are.
    """
    c = _as_contact(contact)
    motion = np.asarray(foot_motion, dtype=float)
    if motion.ndim == c.ndim + 1 and motion.shape[:-1] == c.shape and motion.shape[-1] in (2, 3):
        speed = np.linalg.norm(motion[..., :2], axis=-1)
    elif motion.shape == c.shape:
        speed = np.abs(motion)
    else:
        raise ValueError(
            f"foot_motion must be (..., T, F) speeds or (..., T, F, 2|3) velocities "
            f"matching contact {c.shape}, got {motion.shape}"
        )
    stance = c.sum(axis=-2)
    total = np.where(c, speed, 0.0).sum(axis=-2)
    return np.where(stance > 0, total / np.maximum(stance, 1), np.nan)
