"""The steady part of a traversal: the window of a few strides where the gait is most regular.

A figure of a few strides should show the gait the policy settles into, not the first
seconds (getting up from the spawn, accelerating to the command) nor a stumble.
:func:`steady_window` scores every window of the requested length by the variance of the
stride periods inside it and takes the least.

Conventions as in :mod:`lunarexp.analysis.gait`: ``contact`` is (T, F) bool stance flags,
one sample every ``dt_s`` seconds; a stride runs from a touchdown of a foot to its next
touchdown, and its period is the time between the two. Windows are half-open sample
ranges ``[start_step, stop_step)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

MIN_STRIDES = 2
"""Fewest strides (all feet pooled) for a window's stride-period variance to count."""


@dataclass(frozen=True)
class Window:
    """A window of samples and how regular the strides inside it are."""

    start_step: int
    stop_step: int
    """Exclusive."""
    stride_period_sd_s: tuple[float, ...]
    """Per trace: sd (population) of the stride periods inside the window, s; NaN with
    fewer than :data:`MIN_STRIDES` strides."""

    def start_s(self, dt_s: float) -> float:
        return self.start_step * dt_s

    def stop_s(self, dt_s: float) -> float:
        return self.stop_step * dt_s


def strides(contact: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(touchdown, next_touchdown)`` sample indices of every stride of every foot of a
    (T, F) trace, in foot-major order."""
    c = np.asarray(contact)
    if c.dtype != bool or c.ndim != 2:
        raise ValueError(f"contact must be a bool (T, F) array, got {c.dtype} {c.shape}")
    starts, stops = [], []
    for f in range(c.shape[1]):
        td = np.flatnonzero(~c[:-1, f] & c[1:, f]) + 1
        starts.append(td[:-1])
        stops.append(td[1:])
    return np.concatenate(starts), np.concatenate(stops)


def steady_window(
    contacts: Sequence[np.ndarray],
    dt_s: float,
    window_s: float = 4.0,
    skip_s: float = 2.0,
) -> Window:
    """The window of ``window_s`` seconds, starting no earlier than ``skip_s``, where the
    stride periods vary least, summed over ``contacts`` (traces of the same traversal
    under different contact models, so they share one window).

    A stride counts in a window when both its touchdowns lie inside it. Windows with fewer
    than :data:`MIN_STRIDES` strides in some trace score +inf; among equal scores the
    earliest wins, so a trace without strides (standing, fallen) gets the window at
    ``skip_s``. Traces are cut to the shortest; when that is not longer than ``window_s``
    the window is the whole of it, and ``skip_s`` gives way so that a full window fits.

    Args:
        contacts: (T_i, F) bool stance flags, one array per trace.
        dt_s: sample period, s.
        window_s: window length, s.
        skip_s: earliest window start, s.
    """
    if not contacts:
        raise ValueError("steady_window needs at least one trace")
    if not (dt_s > 0 and window_s > 0 and skip_s >= 0):
        raise ValueError(
            f"need dt_s > 0, window_s > 0, skip_s >= 0; got {dt_s}, {window_s}, {skip_s}"
        )
    n_steps = min(len(c) for c in contacts)
    width = max(int(round(window_s / dt_s)), 1)
    if n_steps <= width:
        starts = np.array([0])
        width = n_steps
    else:
        first = min(int(round(skip_s / dt_s)), n_steps - width)
        starts = np.arange(first, n_steps - width + 1)
    score = np.zeros(len(starts))
    sds = []
    for contact in contacts:
        begin, end = strides(np.asarray(contact)[:n_steps])
        period_s = (end - begin) * dt_s
        inside = (begin[None, :] >= starts[:, None]) & (end[None, :] < starts[:, None] + width)
        count = inside.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = inside @ period_s / count
            var = np.maximum(inside @ period_s**2 / count - mean**2, 0.0)
        var = np.where(count >= MIN_STRIDES, var, np.inf)
        score += var
        sds.append(var)
    best = int(np.argmin(score))
    return Window(
        start_step=int(starts[best]),
        stop_step=int(starts[best] + width),
        stride_period_sd_s=tuple(
            float(np.sqrt(v[best])) if np.isfinite(v[best]) else float("nan") for v in sds
        ),
    )
