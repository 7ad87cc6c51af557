"""Iteration upserts, rollout storage (atomic, bulk) and concurrent writers."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import func, select, text
from sqlalchemy.exc import IntegrityError

from lunarexp.db import (
    FootSample,
    JointSample,
    Rollout,
    RunRegistry,
    TrainIteration,
    TrainRewardTerm,
    delete_iterations_after,
    store_rollout,
    store_rollouts,
    write_iteration,
)

from db_procs import read_message, start
from db_workers import joint_arrays


def new_run(engine, tmp_path, name="a"):
    return (
        RunRegistry(engine)
        .resolve(name.ljust(64, "0"), {"name": name}, "rigid", 0, False, tmp_path / "art")
        .record.id
    )


def iteration(engine, run_id, i, reward, terms):
    write_iteration(
        engine,
        run_id,
        i,
        mean_reward=reward,
        mean_episode_length=100.0,
        steps_per_s=5e4,
        iteration_time_s=0.8,
        reward_curriculum=0.25,
        terrain_difficulty=0.1,
        terms=terms,
        extra={"lr": 1e-3},
    )


def rows(engine, sql, **params):
    with engine.connect() as conn:
        return conn.execute(text(sql), params).all()


def test_iteration_upsert_replaces_row_and_terms(engine, tmp_path):
    run_id = new_run(engine, tmp_path)
    iteration(engine, run_id, 3, 1.0, {"track": 2.0, "energy": -1.0})
    iteration(engine, run_id, 3, 5.0, {"track": 4.0, "feet_air": 0.5})
    with engine.connect() as conn:
        got = conn.execute(select(TrainIteration.mean_reward, TrainIteration.extra)).all()
    assert got == [(5.0, {"lr": 1e-3})]
    terms = rows(engine, "SELECT term, value FROM train_reward_terms ORDER BY term")
    assert terms == [("feet_air", 0.5), ("track", 4.0)]


def test_delete_iterations_after_checkpoint_keeps_earlier_ones(engine, tmp_path):
    run_id = new_run(engine, tmp_path)
    for i in range(6):
        iteration(engine, run_id, i, float(i), {"track": 1.0})
    delete_iterations_after(engine, run_id, 3)
    assert rows(engine, "SELECT iteration FROM train_iterations ORDER BY 1") == [
        (0,),
        (1,),
        (2,),
        (3,),
    ]
    assert rows(engine, "SELECT count(*) FROM train_reward_terms") == [(4,)]


def test_store_rollout_round_trips_values(engine, tmp_path):
    run_id = new_run(engine, tmp_path)
    joints = joint_arrays(300)  # 3600 rows: 28 full multi-row statements and a tail
    joints["torque_nm"][5] = np.nan
    foot = {
        "step": np.repeat(np.arange(3), 2),
        "foot": np.tile(np.array(["FL", "FR"]), 3),
        "contact": np.array([True, False, True, True, False, False]),
        "normal_force_n": np.linspace(0.0, 50.0, 6),
        "slip_speed_m_s": np.zeros(6),
        "foot_x_m": np.arange(6.0),
        "foot_y_m": -np.arange(6.0),
        "foot_z_m": np.full(6, 0.02),
    }
    rollout = {
        "run_id": run_id,
        "scenario": "fast",
        "index": 2,
        "eval_seed": 9,
        "cmd_vx_m_s": 0.5,
        "dt_s": 0.02,
        "mcot": 1.25,
        "fell": False,
    }
    rollout_id = store_rollout(engine, rollout, joints, foot)

    got = rows(engine, 'SELECT scenario, "index", eval_seed, cmd_vx_m_s, fell FROM rollouts')
    assert got == [("fast", 2, 9, 0.5, False)]
    stored = rows(
        engine,
        "SELECT rollout_id, step, joint, joint_kind, torque_nm, qdot_rad_s, "
        "power_mech_w, power_loss_w FROM joint_samples ORDER BY step, joint",
    )
    assert len(stored) == 3600 and {r[0] for r in stored} == {rollout_id}
    order = np.lexsort((joints["joint"], joints["step"]))
    for column, name in enumerate(
        ["step", "joint", "joint_kind", "torque_nm", "qdot_rad_s", "power_mech_w", "power_loss_w"],
        start=1,
    ):
        expected = joints[name][order].tolist()
        if name == "torque_nm":
            assert stored[5][column] is None, "NaN is stored as NULL"
            expected[5] = None
        assert [r[column] for r in stored] == expected, name
    feet = rows(
        engine,
        "SELECT step, foot, contact, normal_force_n, sinkage_m, foot_x_m "
        "FROM foot_samples ORDER BY step, foot",
    )
    assert feet[1] == (0, "FR", False, 10.0, None, 1.0)
    assert [f[2] for f in feet] == foot["contact"].tolist()


def test_store_rollout_rejects_ragged_columns_before_writing(engine, tmp_path):
    run_id = new_run(engine, tmp_path)
    joints = joint_arrays(10)
    joints["qdot_rad_s"] = joints["qdot_rad_s"][:-1]
    with pytest.raises(ValueError, match="qdot_rad_s"):
        store_rollout(engine, {"run_id": run_id, "scenario": "slow", "index": 0}, joints)
    assert rows(engine, "SELECT count(*) FROM rollouts") == [(0,)]


def test_duplicate_rollout_leaves_no_samples_behind(engine, tmp_path):
    run_id = new_run(engine, tmp_path)
    key = {"run_id": run_id, "scenario": "slow", "index": 0}
    store_rollout(engine, key, joint_arrays(10))
    with pytest.raises(IntegrityError):
        store_rollout(engine, key, joint_arrays(20))
    assert rows(engine, "SELECT count(*) FROM joint_samples") == [(120,)]


def test_store_rollouts_gives_each_rollout_its_own_rows_in_one_transaction(engine, tmp_path):
    run_id = new_run(engine, tmp_path)
    batch = [
        ({"run_id": run_id, "scenario": "slow", "index": i}, joint_arrays(steps), None)
        for i, steps in enumerate([3, 5, 2])
    ]
    ids = store_rollouts(engine, batch)
    assert rows(engine, 'SELECT id, "index" FROM rollouts ORDER BY id') == list(
        zip(ids, range(3), strict=True)
    )
    # 12 joints a step; one moments row per rollout, counting its own samples only
    assert rows(
        engine,
        "SELECT rollout_id, count(*) FROM joint_samples GROUP BY rollout_id ORDER BY rollout_id",
    ) == list(zip(ids, [36, 60, 24], strict=True))
    assert rows(
        engine, "SELECT rollout_id, abs_torque_n FROM rollout_moments ORDER BY rollout_id"
    ) == list(zip(ids, [36, 60, 24], strict=True))

    # A rollout key already stored fails the whole call: the new ones before it go too.
    again = [({"run_id": run_id, "scenario": "fast", "index": 0}, joint_arrays(4), None), batch[1]]
    with pytest.raises(IntegrityError):
        store_rollouts(engine, again)
    assert rows(engine, "SELECT count(*) FROM rollouts") == [(3,)]
    assert rows(engine, "SELECT count(*) FROM joint_samples") == [(120,)]


def _write_activity(db_url: str, engine) -> bool:
    """True once the killed writer has started sending sample rows."""
    if db_url.startswith("sqlite"):
        wal = Path(db_url.removeprefix("sqlite:///") + "-wal")
        return wal.exists() and wal.stat().st_size > 4_000_000  # pages spilled mid-insert
    return bool(
        rows(
            engine,
            "SELECT count(*) FROM pg_stat_activity "
            "WHERE state = 'active' AND query LIKE 'COPY joint_samples%'",
        )[0][0]
    )


def test_rollout_killed_mid_write_leaves_nothing(engine, tmp_path, db_url):
    run_id = new_run(engine, tmp_path)
    worker = start("big_rollout", db_url, run_id, 150_000)  # 1.8M rows, several seconds
    assert read_message(worker)["writing"]
    deadline = time.monotonic() + 30
    while not _write_activity(db_url, engine):
        assert worker.poll() is None, "the writer finished before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.02)
    os.kill(worker.pid, signal.SIGKILL)
    worker.wait()
    assert worker.stdout.read() == "", "killed before store_rollout returned"
    assert rows(engine, "SELECT count(*) FROM rollouts") == [(0,)]
    assert rows(engine, "SELECT count(*) FROM joint_samples") == [(0,)]
    store_rollout(engine, {"run_id": run_id, "scenario": "slow", "index": 0}, joint_arrays(5))
    assert rows(engine, "SELECT count(*) FROM joint_samples") == [(60,)]


def test_concurrent_writer_processes_lose_nothing(engine, tmp_path, db_url):
    run_ids = [new_run(engine, tmp_path, name) for name in "abcd"]
    iterations, rollouts, steps = 40, 6, 1000
    start_at = time.time() + 2.0
    workers = [start("write", db_url, r, iterations, rollouts, steps, start_at) for r in run_ids]
    for worker in workers:
        assert read_message(worker) == {"done": True}
        assert worker.wait() == 0, worker.stderr.read()
    with engine.connect() as conn:

        def count(table):
            return conn.execute(select(func.count()).select_from(table)).scalar_one()

        assert count(TrainIteration) == 4 * iterations
        assert count(TrainRewardTerm) == 4 * iterations * 2
        assert count(Rollout) == 4 * rollouts
        assert count(JointSample) == 4 * rollouts * steps * 12
        assert count(FootSample) == 0
