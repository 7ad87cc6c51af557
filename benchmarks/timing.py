"""Interleaved timing for the benchmarks: variants measured in turn (a, b, c, a, b, c, ...)
over several rounds after a warm-up, so a burst of load from elsewhere lands on every
variant alike; each ratio is taken within a round, then summarised by its median and
interquartile range over the rounds.

Single-shot timings on a small shared machine swing by 2x between consecutive runs; the
median of within-round ratios is what stays put.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Mapping

import numpy as np


def interleaved(
    cases: Mapping[str, Callable[[], float | None]], rounds: int, warmup_rounds: int = 1
) -> dict[str, np.ndarray]:
    """Seconds of each case per round, (rounds,) arrays keyed like ``cases``.

    A case returns None to be timed by the wall clock around the call, or its own
    measured seconds (e.g. per substep) to be recorded as is; anything else is an error.
    """
    out: dict[str, list[float]] = {name: [] for name in cases}
    for r in range(warmup_rounds + rounds):
        for name, fn in cases.items():
            t0 = time.perf_counter()
            measured = fn()
            if measured is not None and not isinstance(measured, (int, float)):
                raise TypeError(
                    f"case {name!r} returned {type(measured).__name__}, expected None or seconds"
                )
            seconds = time.perf_counter() - t0 if measured is None else float(measured)
            if r >= warmup_rounds:
                out[name].append(seconds)
    return {name: np.asarray(v) for name, v in out.items()}


def median_iqr(values) -> tuple[float, float]:
    """(median, interquartile range) of a 1-D sample."""
    q25, q50, q75 = np.percentile(np.asarray(values, dtype=float), [25, 50, 75])
    return float(q50), float(q75 - q25)


def summary(name: str, values, digits: int = 4) -> dict[str, float]:
    """``{name: median, name_iqr: interquartile range}``, rounded."""
    med, iqr = median_iqr(values)
    return {name: round(med, digits), f"{name}_iqr": round(iqr, digits)}


def parse_variant(text: str) -> tuple[str, list[str]]:
    """``--variant NAME=KEY=VALUE,KEY=VALUE`` -> (NAME, [KEY=VALUE, ...]) (argparse type)."""
    name, _, overrides = text.partition("=")
    if not name or not overrides:
        raise argparse.ArgumentTypeError(f"--variant {text!r}: expected NAME=KEY=VALUE[,...]")
    return name, overrides.split(",")
