"""lunarexp-runs: the run listing, its formats and the report's filter (on fixture records)."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from datetime import UTC, datetime, timedelta

import pytest
from sqlalchemy import update

from lunarexp.cli.runs import main
from lunarexp.db import Run
from lunarexp.report.runs import machine_label


def test_table_lists_every_run_with_iterations_parent_and_first_error_line(gait_db, capsys):
    assert main(["--db", gait_db[0]]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = lines[0].split()
    assert header[:6] == ["id", "contact", "seed", "status", "iterations", "wall"]
    rows = {line.split()[0]: line for line in lines[2:]}
    assert sorted(rows) == ["1", "2", "3"]
    # Run 1 trained iterations 1-20 of 20; run 2 (soft) went on from its twin's 8 to 20.
    assert "20/20" in rows["1"] and "20/20" in rows["2"]
    assert "0/20" in rows["3"] and "RuntimeError: simulation diverged" in rows["3"]
    assert "Traceback" not in "\n".join(lines)


def test_json_gives_wall_time_from_start_to_finish(gait_db, capsys):
    url, engine = gait_db
    start = datetime(2026, 1, 2, 3, 4, 5, tzinfo=UTC)
    with engine.begin() as conn:
        conn.execute(
            update(Run)
            .where(Run.id == 1)
            .values(started_at=start, finished_at=start + timedelta(minutes=13, seconds=4))
        )
    assert main(["--db", url, "--format", "json"]) == 0
    runs = {r["id"]: r for r in json.loads(capsys.readouterr().out)["runs"]}
    assert runs[1]["wall_time_s"] == 784.0
    assert runs[2]["wall_time_s"] is None  # never started
    assert runs[3]["error"] == "RuntimeError: simulation diverged"
    assert (
        runs[2]["parent_run_id"],
        runs[2]["iterations_done"],
        runs[2]["iterations_planned"],
    ) == (1, 20, 20)

    assert main(["--db", url]) == 0
    assert "13:04" in capsys.readouterr().out


def test_planned_iterations_of_a_soft_run_are_its_soil_phases(gait_db, capsys):
    url, engine = gait_db
    both = {"seed": 0, "scale": {"name": "quick", "iterations": 20, "soft_iterations": 12}}
    with engine.begin() as conn:
        for run_id, name, kind in ((1, "rigid", "mujoco"), (2, "soft", "rft")):
            conn.execute(
                update(Run)
                .where(Run.id == run_id)
                .values(config={**both, "contact": {"name": name, "kind": kind}})
            )
    assert main(["--db", url, "--format", "json"]) == 0
    runs = {r["id"]: r for r in json.loads(capsys.readouterr().out)["runs"]}
    assert (runs[1]["iterations_planned"], runs[2]["iterations_planned"]) == (20, 12)


def test_csv_has_one_row_per_run(gait_db, capsys):
    assert main(["--db", gait_db[0], "--format", "csv"]) == 0
    rows = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert [r["id"] for r in rows] == ["1", "2", "3"]
    assert rows[2]["status"] == "failed" and rows[0]["error"] == ""


def test_where_filters_runs_and_keeps_runs_without_rollouts(gait_db, capsys):
    assert main(["--db", gait_db[0], "--format", "json", "--where", "status = 'failed'"]) == 0
    assert [r["id"] for r in json.loads(capsys.readouterr().out)["runs"]] == [3]
    # A rollouts column keeps the runs that have a matching rollout (run 3 has none).
    assert main(["--db", gait_db[0], "--format", "json", "--where", "fell"]) == 0
    assert [r["id"] for r in json.loads(capsys.readouterr().out)["runs"]] == [1]


def test_nothing_matching_prints_an_empty_listing(gait_db, capsys):
    assert main(["--db", gait_db[0], "--where", "seed > 99"]) == 0
    assert capsys.readouterr().out.strip() == "no runs"


@pytest.mark.parametrize("where", ["seed = 1; DROP TABLE runs", "nope = 1", "max(seed) = 1"])
def test_bad_filter_exits_2_with_a_message(gait_db, capsys, where):
    assert main(["--db", gait_db[0], "--where", where]) == 2
    err = capsys.readouterr().err
    assert "--where" in err and "Traceback" not in err


def test_missing_database_file_exits_2_and_creates_nothing(tmp_path, capsys):
    missing = tmp_path / "none.db"
    assert main(["--db", f"sqlite:///{missing}"]) == 2
    assert "no database file" in capsys.readouterr().err and not missing.exists()


def test_console_script_runs_as_a_process(gait_db):
    done = subprocess.run(
        [sys.executable, "-m", "lunarexp.cli.runs", "--db", gait_db[0], "--format", "json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert len(json.loads(done.stdout)["runs"]) == 3


@pytest.mark.postgres
def test_postgres_listing_matches_sqlite(gait_db, pg_gait_db, capsys):
    listings = []
    for url in (gait_db[0], pg_gait_db[0]):
        assert main(["--db", url, "--format", "json", "--where", "contact = 'rigid'"]) == 0
        runs = json.loads(capsys.readouterr().out)["runs"]
        listings.append([{k: v for k, v in r.items() if k != "created_at"} for r in runs])
    assert listings[0] == listings[1] and [r["id"] for r in listings[0]] == [1, 3]


def test_machine_label_names_cpu_vector_set_and_cores_and_nothing_for_old_runs():
    assert (
        machine_label(
            {"cpu": "AMD EPYC", "cpus": 2, "torch_cpu_capability": "AVX512", "platform": "Linux"}
        )
        == "AMD EPYC (AVX512, 2 CPUs)"
    )
    assert (
        machine_label({"cpu": None, "cpus": 16, "torch_cpu_capability": None})
        == "unknown CPU (16 CPUs)"
    )
    assert machine_label({}) == ""  # a run recorded before schema 6
