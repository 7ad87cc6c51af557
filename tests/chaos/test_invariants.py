"""The invariants checker finds each kind of damage: a checker that passes everything would
make every chaos case pass. One smoke run's database, copied and damaged once per test."""

from __future__ import annotations

import socket
import sqlite3
import subprocess
import sys

import pytest

from .cases import ITERATIONS, copy_record, run_overrides
from .invariants import audit


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The folder of a database with one completed smoke run (6 iterations, 2 traversals
    of each of 2 scenarios) and its artifacts."""
    from lunarexp.config import compose
    from lunarexp.pipeline import run_experiment

    folder = tmp_path_factory.mktemp("recorded")
    run_experiment(compose(run_overrides(folder, 0)))
    return folder


@pytest.fixture
def copy(recorded, tmp_path):
    """A connection to a copy of the recorded database (its run's artifacts copied too)."""
    copy_record(recorded, tmp_path)
    conn = sqlite3.connect(tmp_path / "runs.db")
    yield conn
    conn.close()


def _audit(conn, **kwargs):
    conn.commit()
    (path,) = [row[2] for row in conn.execute("PRAGMA database_list") if row[1] == "main"]
    return audit(f"sqlite:///{path}", **kwargs)


def test_an_undamaged_database_passes_with_every_expected_row_found(copy):
    found = _audit(copy)
    assert found.ok, found.problems
    assert found.runs_by_status == {"completed": 1}
    assert found.evaluations_by_status == {"completed": 1}
    # At least the 6 iterations and the 4 rollouts, each with samples of one step or more.
    assert found.rows_found == found.rows_expected > ITERATIONS + 4 * (1 + 12 + 4 + 1)
    assert (found.rows_lost, found.duplicates, found.integrity) == (0, 0, "ok")


def test_a_lost_sample_is_counted_and_named(copy):
    (rollout_id,) = copy.execute("SELECT min(id) FROM rollouts").fetchone()
    copy.execute(
        "DELETE FROM joint_samples WHERE rollout_id = ? AND step = 0 AND joint = "
        "(SELECT min(joint) FROM joint_samples WHERE rollout_id = ?)",
        (rollout_id, rollout_id),
    )
    found = _audit(copy)
    assert found.rows_lost == 1
    assert any(f"rollout {rollout_id} " in p and "joint samples" in p for p in found.problems)


def test_a_lost_rollout_and_a_lost_iteration_are_counted(copy):
    copy.execute("PRAGMA foreign_keys = ON")
    copy.execute("DELETE FROM rollouts WHERE id = (SELECT max(id) FROM rollouts)")
    copy.execute("DELETE FROM train_iterations WHERE iteration = 3")
    found = _audit(copy)
    assert found.rows_lost == 2
    assert any("train_iterations: missing [3]" in p for p in found.problems)
    assert any("rollouts: missing" in p for p in found.problems)


def test_a_rollout_beyond_the_traversal_count_is_a_duplicate(copy):
    copy.execute(
        'INSERT INTO rollouts (run_id, evaluation_id, scenario, "index", duration_s, dt_s, '
        "created_at) SELECT run_id, evaluation_id, scenario, 2, 0.0, dt_s, created_at "
        "FROM rollouts WHERE id = (SELECT min(id) FROM rollouts)"
    )
    found = _audit(copy)
    assert found.duplicates == 1 and not found.ok


def test_two_runs_of_one_trial_and_contact_are_duplicates(copy):
    copy.execute("UPDATE runs SET study_name = 's', trial_number = 0")
    copy.execute(
        "INSERT INTO runs (config_hash, contact, seed, status, config, created_at, "
        "study_name, trial_number) SELECT 'other', contact, seed, 'failed', config, "
        "created_at, study_name, trial_number FROM runs"
    )
    found = _audit(copy)
    assert any("duplicate runs by study trial" in p for p in found.problems)


def test_a_running_row_of_a_dead_process_is_a_problem_unless_just_killed(copy):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    copy.execute(
        "UPDATE runs SET status = 'running', host = ?, pid = ?, pid_start_ticks = NULL",
        (socket.gethostname(), dead.pid),
    )
    found = _audit(copy)
    assert any(f"running in dead process {dead.pid}" in p for p in found.problems)
    after_kill = _audit(copy, after_kill=True)
    assert after_kill.ok and len(after_kill.orphaned) == 1


def test_a_completed_run_whose_final_checkpoint_is_torn_is_a_problem(copy):
    (artifact_dir,) = copy.execute("SELECT artifact_dir FROM runs").fetchone()
    final = f"{artifact_dir}/checkpoints/model_{ITERATIONS}.pt"
    with open(final, "r+b") as f:
        f.truncate(100)
    found = _audit(copy)
    assert any("completed but its final policy" in p and "unreadable" in p for p in found.problems)


def test_a_short_traversal_that_neither_fell_nor_diverged_is_a_problem(copy):
    copy.execute(
        "UPDATE rollouts SET duration_s = duration_s - dt_s, fell = 0, diverged = 0 "
        "WHERE id = (SELECT min(id) FROM rollouts)"
    )
    found = _audit(copy)
    assert any("neither fell nor diverged" in p for p in found.problems)
