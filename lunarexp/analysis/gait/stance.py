"""The stance rule: stance flags from the vertical ground force of each foot.

One rule for every contact model (:func:`stance_from_force`, :class:`StanceRule`): the
vertical ground force per foot with hysteresis (a foot touches down above
``touchdown_n`` and lifts off below ``liftoff_n``), then minimum durations (a swing
shorter than ``min_swing_s`` is contact flicker and counts as stance; a stance shorter
than ``min_stance_s`` is a graze and counts as swing). Forces in N, durations in s,
samples ``dt_s`` apart; arrays ``(..., T, F)`` as in :mod:`lunarexp.analysis.gait`.
:func:`contact_from_force` is the single-threshold detector (with optional hysteresis)
the rule starts from.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lunarexp.analysis.gait.events import _as_contact, _check_dt

SOFT_CONTACT_LOAD_FRACTION = 0.05
"""Fraction of the static foot load of :data:`SOFT_CONTACT_THRESHOLD_N`."""


def static_foot_load_n(mass_kg: float = 13.5, gravity_m_s2: float = 1.62, n_feet: int = 4) -> float:
    """Vertical load per foot of a robot standing still on all feet, N: m g / n_feet.

    13.5 kg x 1.62 m/s^2 / 4 = 5.47 N for the report's robot on the Moon.
    """
    return mass_kg * gravity_m_s2 / n_feet


SOFT_CONTACT_THRESHOLD_N = SOFT_CONTACT_LOAD_FRACTION * static_foot_load_n()
"""Single force threshold, 5 % x 5.47 N = 0.273 N: the default of
``contact.contact_force_threshold_n``, which marks touchdowns for the foot-impact reward
in training, and of :func:`contact_from_force`. Gait measures use the stance rule
(:class:`StanceRule`) instead: RFT lift on a foot that drags through the top centimetre of
soil exceeds 0.27 N, and without hysteresis or minimum durations a rigid foot's contact
flicker reads as steps."""

STANCE_TOUCHDOWN_N = 1.1
"""Stance rule, both contact models: a foot touches down when its vertical ground force
rises above this, N: 20 % of the static foot load 5.47 N (rounded). A supporting foot
carries the load's share (4-12 N in a walk or trot); on the soil a foot skimming or
dragging through the top centimetre feels up to about 1 N of RFT lift (a foot 9 mm deep
and pulled sideways crossed the old single threshold of 0.27 N and counted as stance)."""

STANCE_LIFTOFF_N = 0.55
"""Stance rule: a foot in stance lifts off when its force falls below this, N (10 % of
the static foot load). Half the touchdown level, so a load that dips while the foot rolls
over does not end the stance."""

MIN_STANCE_S = 0.06
"""Stance rule: a stance shorter than this (3 control steps at 50 Hz) is a graze during a
swing, not a step, s."""

MIN_SWING_S = 0.06
"""Stance rule: a swing shorter than this (3 control steps at 50 Hz) is contact flicker
(a rigid foot that bounces off the ground for a step or two while the robot stands), not
a step, s. Walking and trotting swings at 1-3 Hz last 0.15-0.5 s; the minimum caps the
measurable stride frequency at 1 / (0.06 + 0.06 s) = 8.3 Hz."""


@dataclass(frozen=True)
class StanceRule:
    """The stance rule (module docstring): hysteresis thresholds on the vertical ground
    force, N, and minimum phase durations, s. Defaults: :data:`STANCE_TOUCHDOWN_N`,
    :data:`STANCE_LIFTOFF_N`, :data:`MIN_STANCE_S`, :data:`MIN_SWING_S`."""

    touchdown_n: float = STANCE_TOUCHDOWN_N
    liftoff_n: float = STANCE_LIFTOFF_N
    min_stance_s: float = MIN_STANCE_S
    min_swing_s: float = MIN_SWING_S

    @classmethod
    def from_config(cls, stance_cfg) -> StanceRule:
        """The rule of an ``eval.stance`` config node."""
        return cls(
            float(stance_cfg.touchdown_n),
            float(stance_cfg.liftoff_n),
            float(stance_cfg.min_stance_s),
            float(stance_cfg.min_swing_s),
        )

    def __post_init__(self) -> None:
        values = (self.touchdown_n, self.liftoff_n, self.min_stance_s, self.min_swing_s)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"stance rule values must be finite, got {self}")
        if not 0 <= self.liftoff_n <= self.touchdown_n:
            raise ValueError(f"need 0 <= liftoff_n <= touchdown_n, got {self}")
        if self.min_stance_s < 0 or self.min_swing_s < 0:
            raise ValueError(f"minimum durations must be >= 0, got {self}")


def contact_from_force(
    normal_force_n: np.ndarray,
    threshold_n: float = SOFT_CONTACT_THRESHOLD_N,
    release_n: float | None = None,
) -> np.ndarray:
    """Stance flags from the vertical (normal) foot force.

    Without hysteresis a foot is in stance while ``force > threshold_n``. With
    ``release_n`` (< ``threshold_n``) a foot enters stance when the force rises above
    ``threshold_n`` and leaves it only when the force falls below ``release_n``, so a
    force that hovers around the threshold does not chatter.

    Args:
        normal_force_n: (..., T, F) vertical ground reaction per foot, N (RFT: the
            vertical component of the summed segment forces; rigid: MuJoCo's normal
            contact force). :func:`stance_from_force` applies the full stance rule.
        threshold_n: force above which a foot touches down, N.
        release_n: force below which a foot in stance lifts off, N; None = threshold_n.

    Returns:
        (..., T, F) bool stance flags.
    """
    force = np.asarray(normal_force_n, dtype=float)
    if force.ndim < 2:
        raise ValueError(f"normal_force_n must be (..., T, F), got shape {force.shape}")
    if release_n is None:
        return force > threshold_n
    if release_n > threshold_n:
        raise ValueError(f"release_n ({release_n}) must not exceed threshold_n ({threshold_n})")
    force_t = np.moveaxis(force, -2, 0)
    out = np.empty(force_t.shape, dtype=bool)
    if len(force_t) == 0:
        return np.moveaxis(out, 0, -2)
    state = force_t[0] > threshold_n
    for i, f in enumerate(force_t):
        state = np.where(state, f >= release_n, f > threshold_n)
        out[i] = state
    return np.moveaxis(out, 0, -2)


def stance_from_force(
    normal_force_n: np.ndarray, dt_s: float, rule: StanceRule = StanceRule()
) -> np.ndarray:
    """Stance flags by the stance rule: hysteresis on the force, then minimum durations.

    Args:
        normal_force_n: (..., T, F) vertical ground force per foot, N, one sample per
            ``dt_s`` (each contact model's force read the same way: see
            :func:`contact_from_force`).
        dt_s: sample period, s.
        rule: thresholds and minimum durations.

    Returns:
        (..., T, F) bool stance flags.
    """
    _check_dt(dt_s)
    contact = contact_from_force(normal_force_n, rule.touchdown_n, rule.liftoff_n)
    return drop_short_phases(
        contact, _steps(rule.min_stance_s, dt_s), _steps(rule.min_swing_s, dt_s)
    )


def drop_short_phases(
    contact: np.ndarray, min_stance_steps: int, min_swing_steps: int
) -> np.ndarray:
    """Stance flags with short phases absorbed by their neighbours.

    First every swing shorter than ``min_swing_steps`` samples becomes stance (flicker in a
    stance), then every stance shorter than ``min_stance_steps`` becomes swing (a graze in
    a swing). Runs cut by the start or end of the trace are judged by the samples they
    have. Returns a new (..., T, F) bool array.
    """
    c = _as_contact(contact)
    if min_stance_steps < 0 or min_swing_steps < 0:
        raise ValueError(
            f"minimum durations must be >= 0, got {min_stance_steps}, {min_swing_steps}"
        )
    series_first = np.moveaxis(c, -2, -1)  # (..., F, T)
    flat = series_first.reshape(math.prod(series_first.shape[:-1]), c.shape[-2]).copy()
    for trace in flat:
        _flip_short_runs(trace, False, min_swing_steps)
        _flip_short_runs(trace, True, min_stance_steps)
    return np.moveaxis(flat.reshape(series_first.shape), -1, -2)


def _flip_short_runs(trace: np.ndarray, value: bool, min_len: int) -> None:
    """In place: runs of ``value`` shorter than ``min_len`` samples take the other value."""
    if min_len <= 1 or len(trace) == 0:
        return
    edges = np.flatnonzero(trace[1:] != trace[:-1]) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(trace)]])
    for a, b in zip(starts, ends, strict=True):
        if trace[a] == value and b - a < min_len:
            trace[a:b] = not value


def _steps(duration_s: float, dt_s: float) -> int:
    """Whole samples in a duration, rounded (0.06 s at 0.02 s: 3)."""
    return int(round(duration_s / dt_s))
