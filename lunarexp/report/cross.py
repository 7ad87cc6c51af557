"""Cross-evaluation reports from the record: the transfer matrix and the soil sensitivity.

:func:`cross_rollouts` reads every rollout of a completed evaluation
(:func:`lunarexp.report.evaluations.evaluated_rollouts`) of the policies of one
experiment family (:mod:`lunarexp.report.experiments`: a mixture is refused, a seed
counts once); :func:`transfer_report` and
:func:`zeta_report` turn them into tables (:mod:`.tables.transfer`, :mod:`.tables.zeta`)
and figures (:mod:`lunarexp.analysis.plots.evaluations`), one of each per scenario.
``lunarexp-report --matrix`` and ``--zeta`` print and write them.
"""

from __future__ import annotations

import pandas as pd
from sqlalchemy import Engine

from lunarexp.analysis.plots.evaluations import plot_transfer_matrix, plot_zeta_sensitivity
from lunarexp.report.evaluations import evaluated_rollouts
from lunarexp.report.experiments import select_experiment
from lunarexp.report.figures import ReportFigure
from lunarexp.report.queries import NO_FILTER, Filter, resolve_config
from lunarexp.report.tables import ReportTable
from lunarexp.report.tables.transfer import MATRIX_METRICS, matrix_rollouts, transfer_tables
from lunarexp.report.tables.zeta import ZETA_METRICS, zeta_points, zeta_tables


def cross_rollouts(engine: Engine, flt: Filter = NO_FILTER) -> pd.DataFrame:
    """:func:`evaluated_rollouts` of the rollouts ``flt`` selects, of the kept runs of their
    experiment family; raises :class:`lunarexp.report.MixedExperiments` for several."""
    with engine.connect() as conn:
        flt = resolve_config(conn, flt)
        rollouts = evaluated_rollouts(conn, flt)
        if rollouts.empty:
            return rollouts
        selection = select_experiment(conn, flt, rollouts["run_id"].unique())
    return rollouts[rollouts["run_id"].isin(selection.kept["id"])].reset_index(drop=True)


def transfer_report(
    rollouts: pd.DataFrame, plots: bool = True
) -> tuple[list[ReportTable], list[ReportFigure]]:
    """The transfer matrix tables and (with ``plots``) heat maps, per scenario; empty
    without any rollout of a home or ground-only evaluation."""
    frame = matrix_rollouts(rollouts)
    if frame.empty:
        return [], []
    tables = transfer_tables(frame)
    figures = [
        ReportFigure(
            name=t.name,
            kind="matrix",
            caption=f"{t.title.split(':')[0]}: mean over policies of each cell (rows trained on, "
            "columns evaluated on; the diagonal is each policy on its home ground); "
            "colour per panel.",
            figure=plot_transfer_matrix(t.data, MATRIX_METRICS),
        )
        for t in tables
        if plots and len(t.data)
    ]
    return tables, figures


def zeta_report(
    rollouts: pd.DataFrame, plots: bool = True
) -> tuple[list[ReportTable], list[ReportFigure]]:
    """The soil-sensitivity tables and (with ``plots``) figures, per scenario; empty
    without any granular evaluation."""
    points = zeta_points(rollouts)
    if points.empty:
        return [], []
    tables = zeta_tables(points)
    figures = [
        ReportFigure(
            name=t.name,
            kind="zeta",
            caption=f"{t.title.split(':')[0]}: each granular policy's means over its traversals "
            "against the evaluation zeta (log axis), one line per policy; dotted lines "
            "mark the presets' zetas.",
            figure=plot_zeta_sensitivity(t.data, ZETA_METRICS),
        )
        for t in tables
        if plots
    ]
    return tables, figures
