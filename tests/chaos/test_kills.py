"""SIGKILL at drawn moments of a smoke run (training, a checkpoint write, the home
evaluation's writes), a torn checkpoint file, and relaunches that finish the work, the
database audited after every process (:mod:`cases`, :mod:`invariants`); a SIGKILL in
a schema migration. The kill of a ``lunarexp-eval`` is in the soak only, to keep these
cases to six short processes.

The moments are drawn from one seed (``LUNAREXP_CHAOS_SEED``, default 0), printed with
each step, and every moment must pass: a failure says its seed, and the same seed replays
it (``LUNAREXP_CHAOS_SEED=S pytest tests/chaos/test_kills.py``). The soak, many seeds in
one database: docs/chaos.md."""

from __future__ import annotations

import os

import pytest

from .cases import ITERATIONS, kill_chain, migration_kill, schema_version
from .invariants import sqlite_url

pytestmark = pytest.mark.slow

SEED = int(os.environ.get("LUNAREXP_CHAOS_SEED", "0"))


def test_a_run_killed_in_training_checkpointing_and_evaluation_is_finished_by_relaunches(
    tmp_path,
):
    result = kill_chain(tmp_path, SEED, tear=True)

    assert result.faults == {
        "train": 1,
        "checkpoint": 1,
        "torn checkpoint file": 1,
        "evaluate": 1,
    }
    final = result.final
    assert final.ok, final.problems
    assert final.runs_by_status == {"completed": 1}
    assert final.evaluations_by_status == {"completed": 1}
    assert (final.rows_lost, final.duplicates, final.integrity) == (0, 0, "ok")

    from sqlalchemy import create_engine, text

    engine = create_engine(sqlite_url(tmp_path))
    with engine.connect() as conn:
        iterations = conn.execute(text("SELECT iteration FROM train_iterations")).scalars()
        assert sorted(iterations) == list(range(1, ITERATIONS + 1)), "each iteration once"
        # 2 traversals of each of the 2 scenarios
        assert conn.execute(text("SELECT count(*) FROM rollouts")).scalar() == 4
    engine.dispose()


def test_a_migration_killed_before_its_commit_keeps_the_old_schema_and_a_relaunch_migrates(
    tmp_path,
):
    from lunarexp.db import SCHEMA_VERSION, open_db

    open_db(sqlite_url(tmp_path)).dispose()
    result = migration_kill(tmp_path, SEED)  # checks the versions after each process

    assert result.faults == {"schema migration": 1}
    assert schema_version(tmp_path) == SCHEMA_VERSION
    assert result.final.ok and result.final.runs_by_status == {"completed": 1}
