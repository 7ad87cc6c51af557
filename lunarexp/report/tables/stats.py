"""Statistics of the report tables: moments from partial sums, Student t intervals.

- mean, sd (n - 1 denominator) and max are combined from partial sums
  ``(n, sum, sum of squares, max)``: sd = sqrt((ss - s^2 / n) / (n - 1));
- the difference of two groups' means gets Welch's t interval (independent samples,
  Welch-Satterthwaite degrees of freedom) or, for paired samples such as rigid and soft
  traversals with the same index, the paired t interval; both from ``scipy.stats``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.stats


def stats_from_sums(n: np.ndarray, s: np.ndarray, ss: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and sd (n - 1 denominator; NaN for n < 2) from count, sum and sum of squares."""
    n = np.asarray(n, dtype=float)
    s = np.asarray(s, dtype=float)
    ss = np.asarray(ss, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, s / n, np.nan)
        var = np.where(n > 1, np.maximum(ss - s * mean, 0.0) / (n - 1), np.nan)
    return mean, np.sqrt(var)


def student_t_quantile(p: float, df: float) -> float:
    """The t with P(T <= t) = p for Student's t with ``df`` (> 0) degrees of freedom."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must lie in (0, 1), got {p}")
    if df <= 0:
        raise ValueError(f"df must be positive, got {df}")
    return float(scipy.stats.t.ppf(p, df))


@dataclass(frozen=True)
class WelchInterval:
    """A t interval for a difference of means: Welch's for independent samples, or the
    paired one (``df`` = n - 1)."""

    diff: float
    low: float
    high: float
    df: float


def welch_interval(
    a: Sequence[float], b: Sequence[float], level: float = 0.95
) -> WelchInterval | None:
    """Welch t interval for mean(a) - mean(b); None when either sample has fewer than 2
    values. Welch-Satterthwaite df; with both variances 0 the interval is the point."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if len(a) < 2 or len(b) < 2:
        return None
    diff = float(a.mean() - b.mean())
    if a.var() == 0.0 and b.var() == 0.0:
        return WelchInterval(diff, diff, diff, math.nan)
    res = scipy.stats.ttest_ind(a, b, equal_var=False)
    ci = res.confidence_interval(level)
    return WelchInterval(diff, float(ci.low), float(ci.high), float(res.df))


def paired_interval(
    a: Sequence[float], b: Sequence[float], level: float = 0.95
) -> WelchInterval | None:
    """Paired t interval for mean(a - b) over pairs (a_i, b_i), e.g. the rigid and soft
    traversals with the same index (same start pose, command and terrain); pairs with a
    non-finite side are dropped; None with fewer than 2 pairs; the point ``diff`` when the
    differences agree to 1e-12 relative."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in shape: {a.shape} vs {b.shape}")
    keep = np.isfinite(a) & np.isfinite(b)
    d = a[keep] - b[keep]
    if len(d) < 2:
        return None
    diff = float(d.mean())
    # Differences equal to rounding (a soft rollout that is a rigid one scaled) have no spread:
    # scipy's t test would divide by a variance that is rounding noise.
    if np.allclose(d, d[0], rtol=1e-12, atol=0.0):
        return WelchInterval(diff, diff, diff, float(len(d) - 1))
    ci = scipy.stats.ttest_1samp(d, 0.0).confidence_interval(level)
    return WelchInterval(diff, float(ci.low), float(ci.high), float(len(d) - 1))
