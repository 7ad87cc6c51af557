"""What the report finds for soil minus rigid, per metric and speed: the signs the study's
effects are set against.

Source: Y. Vyas, "Locomotion analysis of a quadruped interacting with the lunar granular
surface" (University of Padua). Its Tables 5 (slow, 0.2 m/s) and 6 (fast, 0.4 m/s) give,
per contact model, the mean and maximum of each metric over 100 traversals (the numbers:
``lunarexp/report/data/published_tables.json``); its text makes claims numbered here as in
the project's list of the report's claims (C1-C17). A sign is that of the report's soil
value minus its rigid value, +1 or -1; None where the report gives none (a table row that
prints the same value for both). Where a table row and the text disagree, the table row
is the sign (it is the measurement) and the note says so.

The report's maxima are over all its traversals; the study's "max" metrics are each
policy's mean over its traversals of the traversal's peak, so only the sign compares.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ReportSign:
    """The report's soil-minus-rigid sign of one metric at each speed, and where it says so."""

    slow: int | None
    fast: int | None
    source: str
    """Claims and table rows, with the printed numbers (soil vs rigid)."""


REPORT_SIGNS: dict[str, ReportSign] = {
    "abs_torque": ReportSign(
        +1,
        +1,
        "C10; Tables 5/6 mean |torque| per joint: 0.521 vs 0.418 N m slow, 0.591 vs 0.519 fast",
    ),
    "abs_torque_max": ReportSign(
        -1,
        -1,
        "C9 (results: lower peaks on soil; the conclusion says they rise); "
        "Tables 5/6 max: 5.97 vs 7.33 N m slow, 6.62 vs 8.41 fast",
    ),
    "mech_power": ReportSign(
        -1, -1, "C11; Tables 5/6 mean per robot: 2.01 vs 2.27 W slow, 3.03 vs 3.59 fast"
    ),
    "mech_power_max": ReportSign(
        +1, -1, "Tables 5/6 max rows only: 15.4 vs 13.8 W slow, 19.3 vs 19.6 fast"
    ),
    "power_loss_no_elec": ReportSign(
        +1, +1, "C12; Tables 5/6 mean per joint: 0.542 vs 0.474 W slow, 0.653 vs 0.613 fast"
    ),
    "power_loss_no_elec_max": ReportSign(
        +1,
        +1,
        "C14 (outliers in the regolith); Tables 5/6 max: 68.5 vs 37.4 W slow, 86.5 vs 49.3 fast",
    ),
    "total_power_no_elec": ReportSign(
        +1,
        None,
        "Tables 5/6 mean per robot: 8.51 vs 7.96 W slow; fast prints 10.9 for both (no sign)",
    ),
    "total_power_no_elec_max": ReportSign(
        +1, +1, "C14; Tables 5/6 max: 90.4 vs 60.8 W slow, 107 vs 79.1 fast"
    ),
    "distance_m": ReportSign(-1, +1, "Tables 5/6 mean: 9.61 vs 10.6 m slow, 10.1 vs 10.0 fast"),
    "total_energy_no_elec_j": ReportSign(
        +1,
        -1,
        "C13 (more energy over 10 m on soil); Tables 5/6 mean: 409 vs 382 J slow, "
        "but 250 vs 252 fast (the fast row contradicts C13)",
    ),
    "mcot": ReportSign(-1, -1, "C11; Tables 5/6 mean: 0.475 vs 0.485 slow, 0.326 vs 0.389 fast"),
    "net_tracking_error": ReportSign(
        +1, +1, "C8 (tracking degraded on soil), C7 (sideslip raises the tracking error), C4"
    ),
    "duty_factor": ReportSign(+1, +1, "C6 (soil gaits: higher duty cycle)"),
    "stride_length_m": ReportSign(-1, -1, "C6 (rigid gaits take wider strides)"),
    "slip_m_s": ReportSign(+1, +1, "C7 (significant sideslip on soil)"),
}
"""Metric key (lunarexp.study.effects.METRICS) -> the report's soil-minus-rigid sign."""


def report_sign(metric: str, speed: str) -> int | None:
    """The report's sign of ``metric`` at ``speed`` (scenario ``slow`` or ``fast``); None
    for a metric or speed the report says nothing about."""
    sign = REPORT_SIGNS.get(metric)
    if sign is None or speed not in ("slow", "fast"):
        return None
    return sign.slow if speed == "slow" else sign.fast
