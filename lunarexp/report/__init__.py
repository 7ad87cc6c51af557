"""The report: traversal, gait, across-seeds and outlier tables and figures from the record.

``build_report(engine, where=...)`` selects the runs of one experiment family
(:mod:`.experiments`; a mixture is refused), runs the queries (:mod:`.queries`) and builds
the tables (:mod:`.tables`), one column per arm of the family; :func:`published_tables`
sets ours beside the publication's (not at smoke scale); :mod:`.figures` writes the PNGs;
``lunarexp-report`` is the CLI.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd
from sqlalchemy import Engine

from lunarexp.report.experiments import MixedExperiments, Selection, select_experiment
from lunarexp.report.queries import (
    Filter,
    FilterError,
    foot_series,
    parse_filter,
    resolve_config,
    rollout_power_partials,
    select_rollouts,
    traversal_partials,
)
from lunarexp.report.tables import (
    REFERENCE_CONTACT,
    ReportTable,
    contact_order,
    gait_table,
    outliers_table,
    paired_interval,
    per_run_means,
    render,
    rollout_gait,
    scenario_order,
    seeds_table,
    student_t_quantile,
    traversal_stats,
    traversal_table,
    welch_interval,
)
from lunarexp.report.tables.published import per_traversal_values, published_table


class EmptyReport(LookupError):
    """No rollouts in the database (or none that match the filter)."""


@dataclass
class Report:
    """Query results and the tables built from them."""

    rollouts: pd.DataFrame
    """One row per selected traversal (:func:`select_rollouts`)."""
    power_partials: pd.DataFrame
    """Per-rollout partial sums over joint samples (:func:`rollout_power_partials`)."""
    tables: list[ReportTable]
    stats: pd.DataFrame | None = None
    """:func:`traversal_stats` of the selected rollouts (what the traversal tables show)."""
    selection: Selection | None = None
    """The experiment family shown and its runs; ``rollouts["contact"]`` holds each run's
    arm label (:attr:`Selection.arms`)."""


def gait_per_rollout(conn, rollouts: pd.DataFrame) -> pd.DataFrame:
    """:func:`rollout_gait` of every rollout with foot samples, one query per rollout so
    memory stays bounded by the longest traversal."""
    rows = []
    for r in rollouts.itertuples(index=False):
        summary = rollout_gait(foot_series(conn, r.rollout_id), float(r.dt_s))
        if summary is not None:
            rows.append(
                {
                    "rollout_id": r.rollout_id,
                    "contact": r.contact,
                    "scenario": r.scenario,
                    **summary,
                }
            )
    return pd.DataFrame(
        rows,
        columns=[
            "rollout_id",
            "contact",
            "scenario",
            "duty_factor",
            "stride_length_m",
            "stride_frequency_hz",
            "swing_height_m",
            "swing_clearance_m",
            "slip_m_s",
            "gait",
        ],
    )


def build_report(engine: Engine, where: str | Filter | None = None, gait: bool = True) -> Report:
    """All tables over the rollouts selected by ``where`` (a ``--where`` string or a
    parsed :class:`Filter`, ``--config`` conditions included), one column per arm of their
    experiment family, every table noting the family. Raises :class:`FilterError` for a
    bad filter, :class:`EmptyReport` when nothing is selected and
    :class:`MixedExperiments` when the selection holds more than one family."""
    flt = where if isinstance(where, Filter) else parse_filter(where)
    with engine.connect() as conn:
        flt = resolve_config(conn, flt)
        rollouts = select_rollouts(conn, flt)
        if rollouts.empty:
            raise EmptyReport(
                "no rollouts match the filter"
                if flt.description
                else "the database holds no rollouts"
            )
        selection = select_experiment(conn, flt, rollouts["run_id"].unique())
        flt, arms = selection.filter, selection.arms
        rollouts = (
            rollouts[rollouts["run_id"].isin(selection.kept["id"])]
            .assign(contact=lambda f: f["run_id"].map(arms))
            .sort_values(
                ["contact", "scenario", "seed", "run_id", "traversal_index"], ignore_index=True
            )
        )
        partials = rollout_power_partials(conn, flt)
        per_traversal = _per_arm(traversal_partials(conn, flt), arms)
        gaits = gait_per_rollout(conn, rollouts) if gait else None
    stats = traversal_stats(per_traversal, rollouts, partials)
    tables = [
        traversal_table(stats, s, per_traversal) for s in scenario_order(rollouts["scenario"])
    ]
    if gaits is not None and not gaits.empty:
        tables.append(gait_table(gaits))
    tables.append(seeds_table(per_run_means(rollouts, partials)))
    tables.append(outliers_table(rollouts, partials))
    for table in tables:
        table.notes.extend(selection.notes)
    return Report(
        rollouts=rollouts, power_partials=partials, tables=tables, stats=stats, selection=selection
    )


def _per_arm(partials: pd.DataFrame, arms: dict[int, str]) -> pd.DataFrame:
    """Per-run traversal partials added up per arm (``contact``) and scenario."""
    frame = partials.assign(contact=partials["run_id"].map(arms)).drop(columns="run_id")
    how = {
        c: "max" if c.endswith("_max") else "sum"
        for c in frame.columns
        if c not in ("contact", "scenario")
    }
    return frame.groupby(["contact", "scenario"], as_index=False, sort=True).agg(how)


def published_tables(report: Report) -> list[ReportTable]:
    """:func:`published_table` of each arm other than the reference (rigid) beside it;
    empty when the report lacks the reference arm or any other, or when its scale is not
    one to set beside the publication (:attr:`Selection.published_refusal`)."""
    contacts = contact_order(report.rollouts["contact"])
    selection = report.selection
    if (
        REFERENCE_CONTACT not in contacts
        or report.stats is None
        or selection is None
        or selection.published_refusal is not None
    ):
        return []
    values = per_traversal_values(report.rollouts, report.power_partials)
    tables = [published_table(report.stats, values, c) for c in contacts if c != REFERENCE_CONTACT]
    for table in tables:
        table.notes.extend(selection.notes)
    return tables


__all__ = [
    "EmptyReport",
    "Filter",
    "FilterError",
    "MixedExperiments",
    "Report",
    "ReportTable",
    "build_report",
    "gait_per_rollout",
    "parse_filter",
    "render",
    "Selection",
    "paired_interval",
    "published_tables",
    "student_t_quantile",
    "welch_interval",
]
