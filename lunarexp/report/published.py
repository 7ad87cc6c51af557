"""The published traversal statistics the report's figures and ``--published`` compare with.

The numbers live in ``lunarexp/report/data/published_tables.json`` (package data), with
their source: the two tables of aggregate locomotion statistics of Y. Vyas, "Locomotion
analysis of a quadruped interacting with the lunar granular surface" (University of
Padua): 100 traversals per contact model, slow = 50 s at 0.2 m/s, fast = 25 s at
0.4 m/s, each covering 10 m on gently sloped terrain, copied as printed (three
significant figures). Metric keys are those of
:data:`lunarexp.report.tables.METRIC_LABELS`; the file's ``reading`` says what one
published value is (per joint or per robot, with or without P_elec) as lunarexp reads
it (docs/report.md, "Beside the published tables"). The publication's terrains are
"rigid" and "soft" (its granular contact).
"""

from __future__ import annotations

import json
from importlib.resources import files
from typing import NamedTuple

DATA_FILE = "data/published_tables.json"
"""Path of the published tables inside the :mod:`lunarexp.report` package."""


class Published(NamedTuple):
    mean: float
    sd: float
    max: float


class PublishedScenario(NamedTuple):
    speed_m_s: float
    duration_s: float
    traversals: int
    """Per contact model."""


def _load() -> dict:
    return json.loads(files("lunarexp.report").joinpath(DATA_FILE).read_text(encoding="utf-8"))


_DATA = _load()

PUBLISHED_SOURCE: dict = _DATA["source"]
"""Title, author, affiliation and table captions of the publication."""

PUBLISHED_READING: dict[str, str] = _DATA["reading"]
"""Metric -> what one published value is, as lunarexp reads it."""

PUBLISHED_METRICS: dict[str, str] = _DATA["metrics"]
"""Metric key -> the row label as printed in the publication, in its row order."""


def _tables(data: dict) -> dict[tuple[str, str], dict[str, Published]]:
    tables: dict[tuple[str, str], dict[str, Published]] = {}
    for row in data["rows"]:
        rec = dict(zip(data["columns"], row, strict=True))
        tables.setdefault((rec["scenario"], rec["terrain"]), {})[rec["metric"]] = Published(
            float(rec["mean"]), float(rec["sd"]), float(rec["max"])
        )
    return tables


PUBLISHED_TRAVERSALS = _tables(_DATA)
"""(scenario, terrain) -> metric -> published mean, sd and max."""

PUBLISHED_TERRAINS = ("rigid", "soft")

PUBLISHED_SCENARIOS = {
    name: PublishedScenario(float(s["speed_m_s"]), float(s["duration_s"]), int(s["traversals"]))
    for name, s in _DATA["scenarios"].items()
}
"""The publication's traversal types: forward command, length, count."""


def published_means(scenario: str, metric: str) -> dict[str, float]:
    """``{"published <terrain>": mean}`` for each terrain the publication gives ``metric``
    for in ``scenario`` (empty for other scenarios or metrics)."""
    return {
        f"published {terrain}": PUBLISHED_TRAVERSALS[(scenario, terrain)][metric].mean
        for terrain in PUBLISHED_TERRAINS
        if metric in PUBLISHED_TRAVERSALS.get((scenario, terrain), {})
    }


UNCOMPARED_SCALES = ("smoke",)
"""Scales whose runs are never set beside the publication: smoke proves the pipeline and
learns nothing (conf/scale/smoke.yaml)."""


def published_refusal(scale_name: str | None) -> str | None:
    """Why runs of ``scale_name`` are not set beside the published tables; None when they
    are (a scale the runs record, not in :data:`UNCOMPARED_SCALES`)."""
    if scale_name is None:
        return (
            "the runs record no scale.name, so nothing says they are meant to compare with "
            "the publication"
        )
    if scale_name in UNCOMPARED_SCALES:
        return (
            f"scale '{scale_name}' is not compared with the publication (it proves the "
            "pipeline and learns nothing)"
        )
    return None
