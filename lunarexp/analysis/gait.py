"""Gait analysis from foot traces: contact detection, per-foot gait parameters, gait type.

Conventions
-----------
- Arrays are time-major, ``(..., T, F)`` for per-foot scalars and ``(..., T, F, 3)`` for
  per-foot vectors, with optional leading batch axes and F = 4 feet. The foot order is
  :data:`FEET` (fl, fr, rl, rr) unless a ``feet`` argument names another: only the
  phase and gait functions depend on it (the robot model, for one, orders its legs
  counter-clockwise, fl, rl, rr, fr; pass that tuple rather than reorder arrays).
  Samples are ``dt_s`` apart (one per control step).
- Positions and velocities are world frame, m and m/s, z up; "horizontal" means x, y.
- ``contact`` is True while a foot is in stance. Stance comes from one rule for every
  contact model (:func:`stance_from_force`, :class:`StanceRule`): the vertical ground
  force per foot with hysteresis (a foot touches down above ``touchdown_n`` and lifts off
  below ``liftoff_n``), then minimum durations (a swing shorter than ``min_swing_s`` is
  contact flicker and counts as stance; a stance shorter than ``min_stance_s`` is a graze
  and counts as swing). A *touchdown* is a sample in contact
  whose previous sample was not; a *lift-off* is a sample in swing whose previous sample
  was in contact. The first sample is neither: a trace that starts in stance has not been
  seen touching down.
- A *stride* runs from one touchdown of a foot to its next touchdown. Per-foot results
  that need a stride (or a completed swing) are NaN for a foot that has none.
- Phases are in cycles, [0, 1), relative to the stride of the front-left foot.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

FEET = ("fl", "fr", "rl", "rr")
"""Default foot order of per-foot axes (front-left, front-right, rear-left, rear-right);
functions that depend on the order take a ``feet`` argument."""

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
        return cls(float(stance_cfg.touchdown_n), float(stance_cfg.liftoff_n),
                   float(stance_cfg.min_stance_s), float(stance_cfg.min_swing_s))

    def __post_init__(self) -> None:
        values = (self.touchdown_n, self.liftoff_n, self.min_stance_s, self.min_swing_s)
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"stance rule values must be finite, got {self}")
        if not 0 <= self.liftoff_n <= self.touchdown_n:
            raise ValueError(f"need 0 <= liftoff_n <= touchdown_n, got {self}")
        if self.min_stance_s < 0 or self.min_swing_s < 0:
            raise ValueError(f"minimum durations must be >= 0, got {self}")

GAIT_TEMPLATES = {
    "pronk": {"fl": 0.0, "fr": 0.0, "rl": 0.0, "rr": 0.0},
    "trot": {"fl": 0.0, "fr": 0.5, "rl": 0.5, "rr": 0.0},
    "pace": {"fl": 0.0, "fr": 0.5, "rl": 0.0, "rr": 0.5},
    "bound": {"fl": 0.0, "fr": 0.0, "rl": 0.5, "rr": 0.5},
}
"""Touchdown phase of each foot relative to fl for the two-beat and one-beat gaits:
trot pairs the diagonals (fl, rr) and (fr, rl), pace the lateral pairs (fl, rl) and
(fr, rr), bound the front pair and the rear pair; pronk lands all feet together."""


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


def stance_from_force(normal_force_n: np.ndarray, dt_s: float,
                      rule: StanceRule = StanceRule()) -> np.ndarray:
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
    return drop_short_phases(contact, _steps(rule.min_stance_s, dt_s), _steps(rule.min_swing_s, dt_s))


def drop_short_phases(contact: np.ndarray, min_stance_steps: int, min_swing_steps: int) -> np.ndarray:
    """Stance flags with short phases absorbed by their neighbours.

    First every swing shorter than ``min_swing_steps`` samples becomes stance (flicker in a
    stance), then every stance shorter than ``min_stance_steps`` becomes swing (a graze in
    a swing). Runs cut by the start or end of the trace are judged by the samples they
    have. Returns a new (..., T, F) bool array.
    """
    c = _as_contact(contact)
    if min_stance_steps < 0 or min_swing_steps < 0:
        raise ValueError(f"minimum durations must be >= 0, got {min_stance_steps}, {min_swing_steps}")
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
    for a, b in zip(starts, ends):
        if trace[a] == value and b - a < min_len:
            trace[a:b] = not value


def _steps(duration_s: float, dt_s: float) -> int:
    """Whole samples in a duration, rounded (0.06 s at 0.02 s: 3)."""
    return int(round(duration_s / dt_s))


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

    def per_foot(c: np.ndarray, pos: np.ndarray) -> float:
        heights = [pos[lo:td, 2].max() - pos[td, 2] for lo, td in _swings(c)]
        return float(np.mean(heights)) if heights else np.nan

    return _per_foot(per_foot, contact, _as_vectors(foot_pos_m, contact, "foot_pos_m"))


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


def phase_offsets(contact: np.ndarray, feet: Sequence[str] = FEET) -> np.ndarray:
    """Touchdown phase of each foot relative to the front-left foot, cycles in [0, 1), (..., F).

    Each touchdown of a foot that falls inside a stride of fl (between two fl touchdowns
    t_k <= t < t_k+1) gets the phase (t - t_k) / (t_k+1 - t_k); the offset is the
    circular mean of those phases (fl itself: 0). NaN where fl has fewer than two
    touchdowns or the foot never touches down within fl's strides. See
    :func:`phase_coherence` for how consistent the phases are. ``feet`` names the
    columns of ``contact`` (it locates fl).
    """
    return _phase_stats(contact, feet)[0]


def phase_coherence(contact: np.ndarray, feet: Sequence[str] = FEET) -> np.ndarray:
    """Length of the mean phase vector of each foot's touchdowns, (..., F), in [0, 1].

    1: the foot lands at the same phase of fl's stride every time; near 0: no fixed phase
    (e.g. it strides at another frequency). NaN where :func:`phase_offsets` is NaN.
    """
    return _phase_stats(contact, feet)[1]


def classify_gait(
    phase_offsets: np.ndarray,
    duty: np.ndarray,
    tol_cycles: float = 0.1,
    coherence: np.ndarray | None = None,
    min_coherence: float = 0.8,
    feet: Sequence[str] = FEET,
) -> str:
    """Name the gait of one rollout from its phase offsets and duty factors.

    Rules, in order:
      - "standing" if every foot has duty 1 (no foot ever lifts), "no gait" if every foot
        has duty 0 (no foot ever touches);
      - "irregular" if an offset is NaN (some foot does not step) or, when ``coherence``
        is given, a foot's coherence is below ``min_coherence``;
      - "pronk", "trot", "pace", "bound" if every offset is within ``tol_cycles``
        (circular distance) of :data:`GAIT_TEMPLATES`;
      - "walk" (four-beat) if the four feet land about a quarter cycle apart: each offset
        within ``tol_cycles`` of a distinct multiple of 0.25 (lateral- and
        diagonal-sequence walks alike). Duty is not required to exceed 0.5: a four-beat
        gait with more flight is still reported as "walk" here;
      - "irregular" otherwise.
    ``tol_cycles`` must stay below 0.125 so that no offset pattern matches two templates.

    Args:
        phase_offsets: (4,) touchdown phases relative to fl, cycles, in the order ``feet``.
        duty: (4,) or scalar duty factors.
        tol_cycles: largest accepted circular distance to a template, cycles.
        coherence: optional (4,) phase coherences (:func:`phase_coherence`).
        min_coherence: smallest coherence of a regular gait.
        feet: the foot of each entry, a permutation of :data:`FEET`.
    """
    if not 0 < tol_cycles < 0.125:
        raise ValueError(f"tol_cycles must lie in (0, 0.125), got {tol_cycles}")
    _check_feet(feet)
    offsets = np.asarray(phase_offsets, dtype=float)
    if offsets.shape != (len(FEET),):
        raise ValueError(f"phase_offsets must have shape (4,), got {offsets.shape}")
    duty_f = np.broadcast_to(np.asarray(duty, dtype=float), offsets.shape)
    if np.all(duty_f >= 1.0):
        return "standing"
    if np.all(duty_f <= 0.0):
        return "no gait"
    if np.any(np.isnan(offsets)):
        return "irregular"
    if coherence is not None and np.any(~(np.asarray(coherence, dtype=float) >= min_coherence)):
        return "irregular"
    for name, template in GAIT_TEMPLATES.items():
        expected = np.array([template[foot] for foot in feet])
        if np.all(_circular_distance(offsets, expected) <= tol_cycles):
            return name
    quarters = np.round(offsets * 4) % 4
    if len(set(quarters.tolist())) == 4 and np.all(
        _circular_distance(offsets, quarters / 4) <= tol_cycles
    ):
        return "walk"
    return "irregular"


def gait_summary(
    contact: np.ndarray,
    foot_pos_m: np.ndarray,
    foot_motion: np.ndarray,
    dt_s: float,
    tol_cycles: float = 0.1,
    feet: Sequence[str] = FEET,
) -> dict[str, float | str]:
    """Gait parameters of one rollout, averaged over the feet that have them.

    Args:
        contact: (T, 4) stance flags.
        foot_pos_m: (T, 4, 3) foot positions, world frame, m.
        foot_motion: (T, 4, 3) foot velocities, m/s, or (T, 4) slip speeds, m/s.
        dt_s: sample period, s.
        tol_cycles: phase tolerance of :func:`classify_gait`.
        feet: foot of each column, a permutation of :data:`FEET`.

    Returns:
        Dict with ``duty_factor``, ``stride_length_m``, ``stride_frequency_hz``,
        ``swing_height_m``, ``slip_m_s`` (means over feet, ignoring NaN feet; NaN if no
        foot has a value) and ``gait`` (:func:`classify_gait`).
    """
    c = _as_contact(contact)
    if c.shape[-1] != len(FEET) or c.ndim != 2:
        raise ValueError(f"gait_summary takes one rollout, contact (T, 4); got {c.shape}")
    duty = duty_factor(c)
    offsets, coherence = _phase_stats(c, feet)
    return {
        "duty_factor": float(duty.mean()),
        "stride_length_m": _nanmean(stride_length_m(c, foot_pos_m)),
        "stride_frequency_hz": _nanmean(stride_frequency_hz(c, dt_s)),
        "swing_height_m": _nanmean(swing_height_m(c, foot_pos_m)),
        "slip_m_s": _nanmean(slip_m_s(c, foot_motion)),
        "gait": classify_gait(offsets, duty, tol_cycles, coherence, feet=feet),
    }


def _phase_stats(contact: np.ndarray, feet: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    c = _as_contact(contact)
    _check_feet(feet)
    lead, n_feet = c.shape[:-2], c.shape[-1]
    if n_feet != len(feet):
        raise ValueError(f"contact has {n_feet} feet, feet names {len(feet)}")
    ref_foot = list(feet).index("fl")
    flat = c.reshape((-1,) + c.shape[-2:])
    offsets = np.full((flat.shape[0], n_feet), np.nan)
    coherence = np.full((flat.shape[0], n_feet), np.nan)
    for n, trace in enumerate(flat):
        ref = _touchdowns(trace[:, ref_foot])
        if len(ref) < 2:
            continue
        for f in range(n_feet):
            td = _touchdowns(trace[:, f])
            td = td[(td >= ref[0]) & (td < ref[-1])]
            if len(td) == 0:
                continue
            k = np.searchsorted(ref, td, side="right") - 1
            phase = (td - ref[k]) / (ref[k + 1] - ref[k])
            mean_vector = np.exp(2j * np.pi * phase).mean()
            offset = np.mod(np.angle(mean_vector) / (2 * np.pi), 1.0)
            offsets[n, f] = 0.0 if offset >= 1.0 else offset  # mod can round -eps up to 1
            coherence[n, f] = min(abs(mean_vector), 1.0)
    return offsets.reshape(lead + (n_feet,)), coherence.reshape(lead + (n_feet,))


def _check_feet(feet: Sequence[str]) -> None:
    if sorted(feet) != sorted(FEET):
        raise ValueError(f"feet must be a permutation of {FEET}, got {tuple(feet)}")


def _circular_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.mod(a - b, 1.0)
    return np.minimum(d, 1.0 - d)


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
    flat_arrays = [a.reshape((-1, n_t, n_feet) + a.shape[c.ndim:]) for a in arrays]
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
        raise ValueError(f"{name} must be (..., T, F, 3) matching contact {c_shape}, got {arr.shape}")
    return arr


def _nanmean(x: np.ndarray) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(np.nanmean(x))


def _check_dt(dt_s: float) -> None:
    if not dt_s > 0:
        raise ValueError(f"dt_s must be positive, got {dt_s}")
