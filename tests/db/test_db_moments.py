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
    return (
        RunRegistry(engine)
        .resolve(name.ljust(64, "0"), {"name": name}, "rigid", 0, False, tmp_path / "art")
        .record.id
    )


def random_samples(rng, steps=50, joints=12, physics=False):
    """Signed values, NaNs scattered in every float column, steps written out of order,
    one step whose mechanical power is NaN at every joint (its robot sum is NULL);
    ``physics`` adds the interval-mean torque columns (NULL on some rows: those fall back
    to the step-end torque)."""
    n = steps * joints
    samples = {
        "step": np.repeat(rng.permutation(steps), joints),
        "joint": np.tile(np.array([f"j{i:02d}" for i in range(joints)], dtype=object), steps),
        "joint_kind": np.tile(
            np.array(["yaw", "pitch", "knee"] * (joints // 3), dtype=object), steps
        ),
        "torque_nm": rng.normal(0.3, 2.0, n),
        "qdot_rad_s": rng.normal(0.0, 1.0, n),
        "power_mech_w": rng.normal(0.5, 3.0, n),
        "power_loss_w": rng.gamma(2.0, 0.5, n),
    }
    if physics:
        samples["torque_abs_mean_nm"] = rng.gamma(2.0, 0.6, n)
        samples["torque_sq_mean_nm2"] = samples["torque_abs_mean_nm"] ** 2 + rng.gamma(1.0, 0.3, n)
        samples["torque_abs_max_nm"] = samples["torque_abs_mean_nm"] + rng.gamma(1.0, 1.0, n)
    for name in (
        "torque_nm",
        "power_mech_w",
        "power_loss_w",
        "torque_abs_mean_nm",
        "torque_sq_mean_nm2",
        "torque_abs_max_nm",
    ):
        if name in samples:
            samples[name][rng.random(n) < 0.05] = np.nan
    samples["power_mech_w"][samples["step"] == 7] = np.nan
    return samples


def moments_by_rollout(conn, sql):
    return {
        row["rollout_id"]: {k: row[k] for k in MOMENT_COLUMNS}
        for row in conn.execute(text(sql)).mappings()
    }


def assert_moments_equal(got, expected):
    """Equal to 1e-9 relative, NULL exactly where expected is NULL."""
    assert [k for k, v in got.items() if v is None] == [k for k, v in expected.items() if v is None]
    assert {k: v for k, v in got.items() if v is not None} == pytest.approx(
        {k: v for k, v in expected.items() if v is not None}, rel=1e-9
    )


def test_moments_written_with_a_rollout_equal_sql_over_its_samples(engine, tmp_path):
    rng = np.random.default_rng(11)
    run_id = new_run(engine, tmp_path, "m")
    cases = [random_samples(rng) for _ in range(3)] + [random_samples(rng, physics=True)]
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


def test_abs_torque_moments_use_the_interval_means_and_fall_back_to_step_end(engine, tmp_path):
    # Step 0, a physics row: substep torques alternating 1 and -3 N m give E|tau| = 2,
    # E[tau^2] = 5, peak 3; step 1, an older step-end row: torque -1.5 N m alone gives
    # |tau| 1.5, tau^2 2.25, peak 1.5.
    run_id = new_run(engine, tmp_path, "t")
    samples = {
        "step": np.array([0, 1]),
        "joint": np.array(["j", "j"], dtype=object),
        "joint_kind": np.array(["yaw", "yaw"], dtype=object),
        "torque_nm": np.array([0.5, -1.5]),
        "torque_abs_mean_nm": np.array([2.0, np.nan]),
        "torque_sq_mean_nm2": np.array([5.0, np.nan]),
        "torque_abs_max_nm": np.array([3.0, np.nan]),
    }
    store_rollout(engine, {"run_id": run_id, "scenario": "slow", "index": 0}, samples)
    with engine.connect() as conn:
        stored = moments_by_rollout(conn, "SELECT * FROM rollout_moments")
        aggregated = moments_by_rollout(conn, rollout_moments_sql("SELECT id FROM rollouts"))
    for moments in (stored, aggregated):
        (row,) = moments.values()
        got = tuple(row[f"abs_torque_{k}"] for k in ("n", "s", "ss", "max"))
        assert got == pytest.approx((2, 2.0 + 1.5, 5.0 + 2.25, 3.0))


def test_rollout_without_joint_samples_has_no_moments_row(engine, tmp_path):
    run_id = new_run(engine, tmp_path, "e")
    empty = {
        "step": np.zeros(0, dtype=int),
        "joint": np.zeros(0, dtype=object),
        "joint_kind": np.zeros(0, dtype=object),
    }
    store_rollout(engine, {"run_id": run_id, "scenario": "slow", "index": 0}, empty)
    with engine.connect() as conn:
        assert conn.execute(select(func.count()).select_from(RolloutMoments)).scalar_one() == 0


def test_deleting_rollouts_or_run_results_deletes_their_moments(engine, tmp_path):
    rng = np.random.default_rng(2)
    runs = [new_run(engine, tmp_path, name) for name in "abc"]
    for run_id in runs:
        store_rollout(
            engine, {"run_id": run_id, "scenario": "slow", "index": 0}, random_samples(rng, 5)
        )
    with begin_write(engine) as conn:
        delete_rollouts(conn, runs[0])
        delete_run_results(conn, runs[1])
    with engine.connect() as conn:
        left = (
            conn.execute(
                text(
                    "SELECT ro.run_id FROM rollout_moments m "
                    "JOIN rollouts ro ON ro.id = m.rollout_id"
                )
            )
            .scalars()
            .all()
        )
        orphans = conn.execute(
            text(
                "SELECT count(*) FROM rollout_moments m WHERE NOT EXISTS "
                "(SELECT 1 FROM rollouts ro WHERE ro.id = m.rollout_id)"
            )
        ).scalar_one()
    assert (left, orphans) == ([runs[2]], 0)
