"""What the database holds of a study: its runs (by config hash) and its evaluation cells.

A study's run is found by the hash of its planned config, so whatever trained it (this
study, a sweep, a plain ``lunarexp``) it counts. A *cell* is one policy (arm, seed) on one
ground: its home evaluation when the ground is the one it was trained on, else its
evaluation with the single override ``contact=<ground>`` (what ``lunarexp-study evaluate``
and ``lunarexp-eval --run ID contact=<ground>`` record). Only a completed evaluation's
rollouts are read, so a study read while it runs shows what has finished.
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd
from sqlalchemy import Engine

from lunarexp.db import RunRegistry
from lunarexp.report.evaluations import policy_evaluations
from lunarexp.report.tables.common import ReportTable
from lunarexp.study.definition import PlannedRun, StudyConfig


@dataclass
class StudyRecord:
    """The study's runs and cells as the database has them now."""

    runs: pd.DataFrame
    """One row per planned run: arm, seed, config_hash, run_id (NaN: not in the database),
    status ('absent' when not there), home_ground, parent_run_id."""
    cells: pd.DataFrame
    """One row per (arm, seed, ground) the study needs: run_id, evaluation_id (NaN: none
    yet), status ('absent' when there is none), home."""

    def completed_cells(self) -> pd.DataFrame:
        """The cells whose evaluation is completed."""
        return self.cells[self.cells["status"] == "completed"]


def read_record(engine: Engine, study: StudyConfig, planned: list[PlannedRun]) -> StudyRecord:
    """The :class:`StudyRecord` of ``planned`` (:func:`lunarexp.study.definition.plan`)."""
    registry = RunRegistry(engine)
    rows = []
    for item in planned:
        run = registry.find(item.config_hash)
        rows.append(
            {
                "arm": item.arm,
                "seed": item.seed,
                "config_hash": item.config_hash,
                "run_id": None if run is None else run.id,
                "status": "absent" if run is None else run.status,
                "home_ground": str(item.cfg.contact.name),
                "parent_run_id": None if run is None else run.parent_run_id,
            }
        )
    runs = pd.DataFrame(
        rows,
        columns=["arm", "seed", "config_hash", "run_id", "status", "home_ground", "parent_run_id"],
    )
    known = [int(i) for i in runs["run_id"].dropna()]
    with engine.connect() as conn:
        evaluations = policy_evaluations(conn, known)
    evaluated = set(study.evaluated_arms)
    cells = []
    for r in runs.itertuples(index=False):
        grounds = [
            r.home_ground,
            *(g for g in study.grounds if r.arm in evaluated and g != r.home_ground),
        ]
        for ground in grounds:
            found = _evaluation(evaluations, r.run_id, ground, ground == r.home_ground)
            cells.append(
                {
                    "arm": r.arm,
                    "seed": r.seed,
                    "ground": ground,
                    "run_id": r.run_id,
                    "home": ground == r.home_ground,
                    "evaluation_id": None if found is None else int(found["id"]),
                    "status": "absent" if found is None else str(found["status"]),
                }
            )
    return StudyRecord(
        runs=runs,
        cells=pd.DataFrame(
            cells, columns=["arm", "seed", "ground", "run_id", "home", "evaluation_id", "status"]
        ),
    )


def _evaluation(evaluations: pd.DataFrame, run_id, ground: str, home: bool):
    """The newest evaluation of run ``run_id`` that is the cell on ``ground``, or None."""
    if run_id is None or pd.isna(run_id):
        return None
    mine = evaluations[evaluations["policy_run_id"] == int(run_id)]
    if home:
        match = mine[mine["home"]]
    else:
        match = mine[
            ~mine["home"]
            & (mine["contact"] == ground)
            & mine["overrides"].map(lambda o: list(o) == [f"contact={ground}"])
        ]
    return None if match.empty else match.iloc[-1]


def status_table(study: StudyConfig, record: StudyRecord) -> ReportTable:
    """Per arm: its seeds' runs (id and status) and how many of its cells are evaluated."""
    rows, runs, cells = [], record.runs, record.cells
    for arm in dict.fromkeys(runs["arm"]):
        mine = runs[runs["arm"] == arm]
        arm_cells = cells[cells["arm"] == arm]
        done = int((arm_cells["status"] == "completed").sum())
        rows.append(
            {
                "Arm": arm,
                "What": study.arms[arm].about,
                "Runs (seed: id status)": "; ".join(
                    f"{r.seed}: {'-' if pd.isna(r.run_id) else int(r.run_id)} {r.status}"
                    for r in mine.itertuples(index=False)
                ),
                "Runs completed": f"{int((mine['status'] == 'completed').sum())}/{len(mine)}",
                "Evaluations completed": f"{done}/{len(arm_cells)}",
                "Grounds": ", ".join(dict.fromkeys(arm_cells["ground"])),
            }
        )
    display = pd.DataFrame(rows)
    if len(display):
        display = display.set_index("Arm")
    total_runs = int((runs["status"] == "completed").sum())
    total_cells = int((cells["status"] == "completed").sum())
    return ReportTable(
        name="status",
        title=f"Study '{study.name}': {total_runs}/{len(runs)} runs and {total_cells}/"
        f"{len(cells)} evaluations completed (scale {study.scale}, {study.traversals} "
        "traversals per scenario)",
        display=display,
        data=pd.concat(
            [runs.assign(kind="run"), cells.assign(kind="evaluation")], ignore_index=True
        ),
    )
