"""Touchdown phases between the feet and the gait they make (trot, pace, walk, ...).

Phases are in cycles, [0, 1), relative to the stride of the front-left foot (between two
of its touchdowns); a foot's offset is the circular mean of the phases of its touchdowns.
The order of the feet (the columns of ``contact``, the entries of offsets) is a ``feet``
argument, a permutation of :data:`lunarexp.analysis.gait.events.FEET`;
:data:`GAIT_TEMPLATES` name each foot, so any order works.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lunarexp.analysis.gait.events import FEET, _as_contact, _touchdowns

GAIT_TEMPLATES = {
    "pronk": {"fl": 0.0, "fr": 0.0, "rl": 0.0, "rr": 0.0},
    "trot": {"fl": 0.0, "fr": 0.5, "rl": 0.5, "rr": 0.0},
    "pace": {"fl": 0.0, "fr": 0.5, "rl": 0.0, "rr": 0.5},
    "bound": {"fl": 0.0, "fr": 0.0, "rl": 0.5, "rr": 0.5},
}
"""Touchdown phase of each foot relative to fl for the two-beat and one-beat gaits:
trot pairs the diagonals (fl, rr) and (fr, rl), pace the lateral pairs (fl, rl) and
(fr, rr), bound the front pair and the rear pair; pronk lands all feet together."""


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
