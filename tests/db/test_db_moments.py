"""rollout_moments: written with each rollout, equal to the SQL aggregation over its
stored samples, deleted with it."""

from __future__ import annotations

import numpy as np
import pytest
from sqlalchemy import func, select, text

from lunarexp.db import RolloutMoments, RunRegistry, begin_write, delete_run_results, store_rollout
from lunarexp.db.moments import MOMENT_COLUMNS, rollout_moments_sql
from lunarexp.db.writes import delete_rollouts


def new_run(engine, tmp_path, name):
    return RunRegistry(engine).resolve(
        name.ljust(64, "0"), {"name": name}, "rigid", 0, False, tmp_path / "art"
    ).run.id


def random_samples(rng, steps=50, joints=12):
    """Signed values, NaNs scattered in every float column, steps written out of order,
    one step whose mechanical power is NaN at every joint (its robot sum is NULL)."""
    n = steps * joints
    samples = {
        "step": np.repeat(rng.permutation(steps), joints),
        "joint": np.tile(np.array([f"j{i:02d}" for i in range(joints)], dtype=object), steps),
        "joint_kind": np.tile(np.array(["yaw", "pitch", "knee"] * (joints // 3), dtype=object), steps),
        "torque_nm": rng.normal(0.3, 2.0, n),
        "qdot_rad_s": rng.normal(0.0, 1.0, n),
        "power_mech_w": rng.normal(0.5, 3.0, n),
        "power_loss_w": rng.gamma(2.0, 0.5, n),
    }
    for name in ("torque_nm", "power_mech_w", "power_loss_w"):
        samples[name][rng.random(n) < 0.05] = np.nan
    samples["power_mech_w"][samples["step"] == 7] = np.nan
    return samples


def moments_by_rollout(conn, sql):
    return {row["rollout_id"]: {k: row[k] for k in MOMENT_COLUMNS}
            for row in conn.execute(text(sql)).mappings()}


def assert_moments_equal(got, expected):
    """Equal to 1e-9 relative, NULL exactly where expected is NULL."""
    assert [k for k, v in got.items() if v is None] == [k for k, v in expected.items() if v is None]
    assert {k: v for k, v in got.items() if v is not None} == pytest.approx(
        {k: v for k, v in expected.items() if v is not None}, rel=1e-9)


def test_moments_written_with_a_rollout_equal_sql_over_its_samples(engine, tmp_path):
    rng = np.random.default_rng(11)
    run_id = new_run(engine, tmp_path, "m")
    cases = [random_samples(rng) for _ in range(3)]
    cases.append({**random_samples(rng, steps=5), "torque_nm": None})  # column absent: all NULL
    for index, samples in enumerate(cases):
        store_rollout(engine, {"run_id": run_id, "scenario": "slow", "index": index}, samples)
    with engine.connect() as conn:
        stored = moments_by_rollout(conn, "SELECT * FROM rollout_moments")
        aggregated = moments_by_rollout(conn, rollout_moments_sql("SELECT id FROM rollouts"))
    assert sorted(stored) == sorted(aggregated) and len(stored) == len(cases)
    for rollout_id, expected in aggregated.items():
        assert_moments_equal(stored[rollout_id], expected)
    last = stored[max(stored)]
    assert (last["abs_torque_n"], last["abs_torque_s"], last["abs_torque_max"]) == (0, None, None)
    assert stored[min(stored)]["mech_power_n"] == 49, "the all-NaN step has no robot power"


def test_rollout_without_joint_samples_has_no_moments_row(engine, tmp_path):
    run_id = new_run(engine, tmp_path, "e")
    empty = {"step": np.zeros(0, dtype=int), "joint": np.zeros(0, dtype=object),
             "joint_kind": np.zeros(0, dtype=object)}
    store_rollout(engine, {"run_id": run_id, "scenario": "slow", "index": 0}, empty)
    with engine.connect() as conn:
        assert conn.execute(select(func.count()).select_from(RolloutMoments)).scalar_one() == 0


def test_deleting_rollouts_or_run_results_deletes_their_moments(engine, tmp_path):
    rng = np.random.default_rng(2)
    runs = [new_run(engine, tmp_path, name) for name in "abc"]
    for run_id in runs:
        store_rollout(engine, {"run_id": run_id, "scenario": "slow", "index": 0}, random_samples(rng, 5))
    with begin_write(engine) as conn:
        delete_rollouts(conn, runs[0])
        delete_run_results(conn, runs[1])
    with engine.connect() as conn:
        left = conn.execute(
            text("SELECT ro.run_id FROM rollout_moments m JOIN rollouts ro ON ro.id = m.rollout_id")
        ).scalars().all()
        orphans = conn.execute(text(
            "SELECT count(*) FROM rollout_moments m WHERE NOT EXISTS "
            "(SELECT 1 FROM rollouts ro WHERE ro.id = m.rollout_id)")).scalar_one()
    assert (left, orphans) == ([runs[2]], 0)
