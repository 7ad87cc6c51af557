"""Foot traces and their events: shape checks, touchdowns, swings, per-foot mapping.

Conventions (those of :mod:`lunarexp.analysis.gait`): ``contact`` is a bool
``(..., T, F)`` array, True while a foot is in stance, feet in the order :data:`FEET`
unless a ``feet`` argument names another; vectors are ``(..., T, F, 3)``, world frame.
A *touchdown* is a sample in contact whose previous sample was not; a *lift-off* a
sample in swing whose previous sample was in contact; the first sample is neither.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

FEET = ("fl", "fr", "rl", "rr")
"""Default foot order of per-foot axes (front-left, front-right, rear-left, rear-right);
functions that depend on the order take a ``feet`` argument."""


def _touchdowns(c: np.ndarray) -> np.ndarray:
    return np.flatnonzero(~c[:-1] & c[1:]) + 1


def _swings(c: np.ndarray) -> list[tuple[int, int]]:
    """(first swing sample, touchdown sample) of every swing that starts with a lift-off."""
    liftoffs = np.flatnonzero(c[:-1] & ~c[1:]) + 1
    touchdowns = _touchdowns(c)
    swings = []
    for lo in liftoffs:
        later = touchdowns[touchdowns > lo]
        if len(later):
            swings.append((int(lo), int(later[0])))
    return swings


def _per_foot(fn: Callable[..., float], contact: np.ndarray, *arrays: np.ndarray) -> np.ndarray:
    """Apply ``fn(contact_1d, *array_slices)`` to every (batch, foot) and stack (..., F)."""
    c = _as_contact(contact)
    lead, (n_t, n_feet) = c.shape[:-2], c.shape[-2:]
    flat_c = c.reshape(-1, n_t, n_feet)
    flat_arrays = [a.reshape((-1, n_t, n_feet) + a.shape[c.ndim :]) for a in arrays]
    out = np.empty((flat_c.shape[0], n_feet))
    for n in range(flat_c.shape[0]):
        for f in range(n_feet):
            out[n, f] = fn(flat_c[n, :, f], *(a[n, :, f] for a in flat_arrays))
    return out.reshape(lead + (n_feet,))


def _as_contact(contact: np.ndarray) -> np.ndarray:
    c = np.asarray(contact)
    if c.dtype != bool:
        raise ValueError(f"contact must be a bool array, got dtype {c.dtype}")
    if c.ndim < 2:
        raise ValueError(f"contact must be (..., T, F), got shape {c.shape}")
    return c


def _as_vectors(x: np.ndarray, contact: np.ndarray, name: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    c_shape = np.shape(contact)
    if arr.shape[:-1] != c_shape or arr.shape[-1] != 3:
        raise ValueError(
            f"{name} must be (..., T, F, 3) matching contact {c_shape}, got {arr.shape}"
        )
    return arr


def _check_dt(dt_s: float) -> None:
    if not dt_s > 0:
        raise ValueError(f"dt_s must be positive, got {dt_s}")
