"""The study's tables from the database, and the files and page they are written to.

``effects.csv`` / ``effects.md`` (the effects table), ``effects_by_seed.csv`` (the per-seed
differences every interval is computed from, with both sides), ``cells.csv`` (each
policy's mean per ground, speed and metric), ``status.md`` and, with ``html``,
``study.html``: one self-contained page (the report page's style and security policy) with
the status, the effects and the report's signs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd
from sqlalchemy import Engine

from lunarexp.db.location import display_url
from lunarexp.db.models import utc_now
from lunarexp.report.html import _STYLE, CONTENT_SECURITY_POLICY, esc, report_table_html
from lunarexp.report.tables.common import ReportTable
from lunarexp.report.tables.formats import render
from lunarexp.study.claims import REPORT_SIGNS
from lunarexp.study.definition import PlannedRun, StudyConfig
from lunarexp.study.effects import (
    METRICS,
    compute_effects,
    contrasts,
    effects_table,
    read_cell_values,
)
from lunarexp.study.record import StudyRecord, read_record, status_table


@dataclass
class StudyOutputs:
    """Everything the study's files show."""

    record: StudyRecord
    status: ReportTable
    values: pd.DataFrame
    """Per-cell means (:func:`lunarexp.study.effects.cell_values`)."""
    effects: pd.DataFrame
    by_seed: pd.DataFrame
    table: ReportTable


def speeds_of(planned: list[PlannedRun]) -> list[str]:
    """The evaluation scenarios (speeds) of the study's runs, in config order."""
    names: dict[str, None] = {}
    for item in planned:
        names.update({str(s.name): None for s in item.cfg.eval.scenarios})
    return list(names)


def study_outputs(
    engine: Engine, study: StudyConfig, planned: list[PlannedRun], gait: bool = True
) -> StudyOutputs:
    """The study's status and effects from what the database holds now."""
    record = read_record(engine, study, planned)
    with engine.connect() as conn:
        values = read_cell_values(conn, record.completed_cells(), gait=gait)
    effects, by_seed = compute_effects(values, contrasts(study), speeds_of(planned))
    status = status_table(study, record)
    note = (
        f"Study '{study.name}', scale {study.scale}, {study.traversals} traversals per "
        f"scenario; per-seed values are each policy's mean over its traversals "
        "(effects_by_seed.csv). Read while the study runs, only completed runs and "
        "evaluations count."
    )
    return StudyOutputs(
        record=record,
        status=status,
        values=values,
        effects=effects,
        by_seed=by_seed,
        table=effects_table(effects, [note]),
    )


def signs_table() -> ReportTable:
    """The report's soil-minus-rigid signs per metric and speed, with their source."""
    text = {1: "+", -1: "-", None: ""}
    rows = [
        {"Metric": METRICS[m], "slow": text[s.slow], "fast": text[s.fast], "Source": s.source}
        for m, s in REPORT_SIGNS.items()
    ]
    return ReportTable(
        name="report_signs",
        title="The report's soil - rigid signs (lunarexp/study/claims.py)",
        display=pd.DataFrame(rows).set_index("Metric"),
        data=pd.DataFrame(rows),
    )


def write_outputs(out: Path, outputs: StudyOutputs, db_url: str, html: bool = False) -> list[Path]:
    """Write the study's files into ``out`` (created); returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    files = {
        "effects.csv": outputs.effects.to_csv(index=False),
        "effects.md": render(outputs.table, "markdown"),
        "effects_by_seed.csv": outputs.by_seed.to_csv(index=False),
        "cells.csv": outputs.values.to_csv(index=False),
        "status.md": render(outputs.status, "markdown"),
    }
    if html:
        files["study.html"] = study_page(outputs, db_url)
    written = []
    for name, content in files.items():
        path = out / name
        path.write_text(content, encoding="utf-8")
        written.append(path)
    return written


def study_page(outputs: StudyOutputs, db_url: str) -> str:
    """The study's page: status, effects and the report's signs, self-contained."""
    sections = [
        ("status", "Runs and evaluations", report_table_html(outputs.status)),
        ("effects", "Effects", report_table_html(outputs.table)),
        ("signs", "The report's signs", report_table_html(signs_table())),
    ]
    nav = "".join(f'<li><a href="#{i}">{esc(t)}</a></li>' for i, t, _ in sections)
    body = "".join(f'<section id="{i}"><h2>{esc(t)}</h2>{b}</section>' for i, t, b in sections)
    # The report page's style sheet and security policy: both pages look and behave alike.
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f'<meta http-equiv="Content-Security-Policy" content="{CONTENT_SECURITY_POLICY}">'
        f"<title>lunarexp study</title><style>{_STYLE}</style></head><body>"
        f"<header><h1>lunarexp study</h1><p>Database <code>{esc(display_url(db_url))}</code>, "
        f"written {utc_now():%Y-%m-%d %H:%M} UTC.</p><nav><ol>{nav}</ol></nav></header>"
        f"<main>{body}</main></body></html>\n"
    )
