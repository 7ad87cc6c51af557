"""What every report table shares: the table record, the order of contacts and scenarios,
and the number format.

A :class:`ReportTable` holds ``data``, the numbers in long format (what CSV gets), and
``display``, the formatted strings (what markdown and LaTeX get). Columns list the
reference contact (:data:`REFERENCE_CONTACT`, rigid) first, rows the report's scenarios
(slow, then fast) first; numbers are written to three significant figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

REFERENCE_CONTACT = "rigid"
"""Contact model listed first and subtracted from in the across-seeds differences."""


@dataclass
class ReportTable:
    """One table of the report."""

    name: str
    """File stem (``traversal_slow``)."""
    title: str
    display: pd.DataFrame
    """Formatted strings; the index is the first column."""
    data: pd.DataFrame
    """Numbers, long format."""
    notes: list[str] = field(default_factory=list)


def contact_order(contacts: Sequence[str]) -> list[str]:
    """The reference contact first, then the others alphabetically."""
    unique = sorted(set(contacts))
    return sorted(unique, key=lambda c: (c != REFERENCE_CONTACT, c))


def scenario_order(scenarios: Sequence[str]) -> list[str]:
    """The report's order (slow, then fast), then any other scenario alphabetically."""
    unique = set(scenarios)
    return [s for s in ("slow", "fast") if s in unique] + sorted(unique - {"slow", "fast"})


def fmt(x: float | None) -> str:
    """Three significant figures, as in the report's tables; "n/a" for a missing value."""
    if x is None or not np.isfinite(x):
        return "n/a"
    if abs(x) >= 1000:
        return f"{x:.0f}"
    return f"{x:.3g}"
