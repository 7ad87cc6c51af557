"""The published traversal statistics the report's figures are compared with.

Source: Y. Vyas, "Locomotion analysis of a quadruped interacting with the lunar granular
surface" (University of Padua), the two tables of aggregate locomotion statistics:
100 traversals per contact model, slow = 50 s at 0.2 m/s, fast = 25 s at 0.4 m/s, each
covering 10 m on gently sloped terrain. Numbers are copied as printed (three significant
figures). Metric keys are those of :data:`lunarexp.report.tables.METRIC_LABELS`; what
one value is (per joint, per robot, per traversal) is said there. The publication's
terrains are "rigid" and "soft" (its granular contact).
"""

from __future__ import annotations

from typing import NamedTuple


class Published(NamedTuple):
    mean: float
    sd: float
    max: float


PUBLISHED_TRAVERSALS: dict[tuple[str, str], dict[str, Published]] = {
    ("slow", "rigid"): {
        "abs_torque": Published(0.418, 0.685, 7.33),
        "mech_power": Published(2.27, 2.04, 13.8),
        "power_loss": Published(0.474, 1.85, 37.4),
        "total_power": Published(7.96, 8.76, 60.8),
        "distance_m": Published(10.6, 0.251, 11.3),
        "total_energy_j": Published(382.0, 12.7, 407.0),
        "mcot": Published(0.485, 0.0256, 0.510),
    },
    ("slow", "soft"): {
        "abs_torque": Published(0.521, 0.688, 5.97),
        "mech_power": Published(2.01, 1.45, 15.4),
        "power_loss": Published(0.542, 1.57, 68.5),
        "total_power": Published(8.51, 7.00, 90.4),
        "distance_m": Published(9.61, 0.518, 12.0),
        "total_energy_j": Published(409.0, 14.5, 439.0),
        "mcot": Published(0.475, 0.0209, 0.532),
    },
    ("fast", "rigid"): {
        "abs_torque": Published(0.519, 0.743, 8.41),
        "mech_power": Published(3.59, 3.15, 19.6),
        "power_loss": Published(0.613, 2.31, 49.3),
        "total_power": Published(10.9, 11.8, 79.1),
        "distance_m": Published(10.0, 0.061, 10.2),
        "total_energy_j": Published(252.0, 5.64, 260.0),
        "mcot": Published(0.389, 0.0246, 0.419),
    },
    ("fast", "soft"): {
        "abs_torque": Published(0.591, 0.734, 6.62),
        "mech_power": Published(3.03, 2.37, 19.3),
        "power_loss": Published(0.653, 1.86, 86.5),
        "total_power": Published(10.9, 9.0, 107.0),
        "distance_m": Published(10.1, 0.18, 10.5),
        "total_energy_j": Published(250.0, 11.7, 278.0),
        "mcot": Published(0.326, 0.0267, 0.386),
    },
}
"""(scenario, terrain) -> metric -> published mean, sd and max."""

PUBLISHED_TERRAINS = ("rigid", "soft")


class PublishedScenario(NamedTuple):
    speed_m_s: float
    duration_s: float
    traversals: int
    """Per contact model."""


PUBLISHED_SCENARIOS = {
    "slow": PublishedScenario(0.2, 50.0, 100),
    "fast": PublishedScenario(0.4, 25.0, 100),
}
"""The publication's traversal types: forward command, length, count."""


def published_means(scenario: str, metric: str) -> dict[str, float]:
    """``{"published <terrain>": mean}`` for each terrain the publication gives ``metric``
    for in ``scenario`` (empty for other scenarios or metrics)."""
    return {f"published {terrain}": PUBLISHED_TRAVERSALS[(scenario, terrain)][metric].mean
            for terrain in PUBLISHED_TERRAINS
            if metric in PUBLISHED_TRAVERSALS.get((scenario, terrain), {})}
