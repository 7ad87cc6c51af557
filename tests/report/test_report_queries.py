"""The --where filter accepts the documented subset and nothing else; SQL aggregates equal
pandas over the raw rows; Welch intervals cover at the nominal rate."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sqlalchemy import text

from lunarexp.report import build_report
from lunarexp.report.queries import (
    FilterError,
    parse_filter,
    rollout_power_partials,
    select_rollouts,
)
from lunarexp.report.tables import welch_interval


@pytest.mark.parametrize(
    ("where", "sql", "params"),
    [
        (
            "seed < 3 AND scenario = 'slow'",
            '(r."seed" < :w0 AND ro."scenario" = :w1)',
            {"w0": 3, "w1": "slow"},
        ),
        (
            "contact IN ('rigid', 'soft') OR NOT fell",
            '(r."contact" IN (:w0, :w1) OR NOT ro."fell" = :w2)',
            {"w0": "rigid", "w1": "soft", "w2": True},
        ),
        (
            '"index" >= -1.5 and runs.id <> 2',
            '(ro."index" >= :w0 AND r."id" <> :w1)',
            {"w0": -1.5, "w1": 2},
        ),
        (
            "(seed = 0 OR seed == 1) AND mcot IS NOT NULL",
            '((r."seed" = :w0 OR r."seed" = :w1) AND ro."mcot" IS NOT NULL)',
            {"w0": 0, "w1": 1},
        ),
        ("contact = 'it''s'", '(r."contact" = :w0)', {"w0": "it's"}),
        (
            "rollouts.created_at > '2020-01-01' AND seed NOT IN (4)",
            '(ro."created_at" > :w0 AND r."seed" NOT IN (:w1))',
            {"w0": "2020-01-01", "w1": 4},
        ),
    ],
)
def test_filter_accepts_whitelisted_sql_and_binds_literals(where, sql, params):
    flt = parse_filter(where)
    assert (flt.sql, flt.params) == (sql, params)


@pytest.mark.parametrize(
    ("where", "offending"),
    [
        ("seed = 1; DROP TABLE runs", "';'"),
        ("seed = 1 -- comment", "'--'"),
        ("seed IN (SELECT id FROM runs)", "'SELECT'"),
        ("abs(seed) > 1", "'abs'"),
        ("password = 'x'", "'password'"),
        ("id = 1", "'id'"),
        ("config = '{}'", "'config'"),
        ("seed = NULL", "'NULL'"),
        ("seed 1", "'1'"),
        ("seed = 1 seed", "'seed'"),
        ("runs.nope = 1", "'runs.nope'"),
        ("seed + 1 = 2", "'+'"),
        ("(seed = 1", "ends early"),
    ],
)
def test_filter_rejects_everything_else_naming_the_token(where, offending):
    with pytest.raises(FilterError, match=offending.replace("(", r"\(").replace("+", r"\+")):
        parse_filter(where)


def test_filter_selects_the_same_rollouts_as_pandas(hand_db):
    _, engine = hand_db
    with engine.connect() as conn:
        everything = select_rollouts(conn)
        chosen = select_rollouts(conn, parse_filter("seed < 1 AND scenario = 'slow' AND NOT fell"))
    expected = everything[
        (everything["seed"] < 1) & (everything["scenario"] == "slow") & ~everything["fell"]
    ]
    assert chosen["rollout_id"].tolist() == expected["rollout_id"].tolist()
    assert len(chosen) == 6  # rigid, soft and soft_report seed 0, 2 slow traversals each


def test_sql_statistics_equal_pandas_over_raw_rows(random_db):
    _, engine = random_db
    where = "seed <= 1 OR contact = 'soft'"
    report = build_report(engine, where, gait=False)
    with engine.connect() as conn:
        raw = pd.read_sql(
            text(
                "SELECT js.*, r.contact, r.seed, ro.scenario FROM joint_samples js "
                "JOIN rollouts ro ON ro.id = js.rollout_id JOIN runs r ON r.id = ro.run_id"
            ),
            conn,
        )
        rollouts = pd.read_sql(
            text("SELECT ro.*, r.contact, r.seed FROM rollouts ro JOIN runs r ON r.id = ro.run_id"),
            conn,
        )
    raw = raw[(raw["seed"] <= 1) | (raw["contact"] == "soft")]
    rollouts = rollouts[(rollouts["seed"] <= 1) | (rollouts["contact"] == "soft")]
    raw["abs_torque"] = raw["torque_nm"].abs()
    per_step = (
        raw.groupby(["contact", "scenario", "rollout_id", "step"])
        .agg(
            mech_power=("power_mech_w", "sum"),
            total_power=("power_mech_w", lambda s: (s + raw.loc[s.index, "power_loss_w"]).sum()),
        )
        .reset_index()
    )
    sources = {
        "abs_torque": raw,
        "power_loss": raw.rename(columns={"power_loss_w": "power_loss"}),
        "mech_power": per_step,
        "total_power": per_step,
        "distance_m": rollouts,
        "total_energy_j": rollouts,
        "mcot": rollouts,
    }
    checked = 0
    for t in report.tables[:2]:
        for _, row in t.data.iterrows():
            if row["metric"] not in sources:
                continue
            frame = sources[row["metric"]]
            values = frame[
                (frame["contact"] == row["contact"]) & (frame["scenario"] == row["scenario"])
            ][row["metric"]]
            values = values.dropna()
            assert (row["n"], row["mean"], row["sd"], row["max"]) == pytest.approx(
                (len(values), values.mean(), values.std(ddof=1), values.max()), rel=1e-9
            )
            checked += 1
    assert checked == 2 * 2 * len(sources)


def test_moments_stored_at_write_time_equal_the_sql_aggregation(random_db):
    # random_db's power_loss_w has NaN samples (stored as NULL); the SQL aggregation over
    # joint_samples is what rollout_power_partials falls back to for rollouts without a
    # rollout_moments row, so deleting rows there switches the source, not the result.
    _, engine = random_db
    flt = parse_filter("seed <= 1 OR contact = 'soft'")
    with engine.connect() as conn:
        stored = rollout_power_partials(conn, flt)
    assert len(stored) == 20 and (stored["power_loss_n"] < stored["abs_torque_n"]).any()
    for deleted in ("rollout_id % 2 = 0", "1 = 1"):
        with engine.begin() as conn:
            conn.execute(text(f"DELETE FROM rollout_moments WHERE {deleted}"))
        with engine.connect() as conn:
            recomputed = rollout_power_partials(conn, flt)
        pd.testing.assert_frame_equal(recomputed, stored, check_exact=False, rtol=1e-9)


def test_welch_interval_covers_the_true_difference_95_percent_of_the_time():
    rng = np.random.default_rng(1)
    trials, hits = 2000, 0
    for _ in range(trials):
        a = rng.normal(1.0, 1.0, 4)
        b = rng.normal(0.0, 3.0, 6)
        interval = welch_interval(a, b)
        hits += interval.low <= 1.0 <= interval.high
    # Binomial sd at p = 0.95 over 2000 trials is 0.005; allow 3 sd either side.
    assert abs(hits / trials - 0.95) < 0.015


def test_welch_interval_needs_two_values_per_side():
    assert welch_interval([1.0], [1.0, 2.0]) is None
    # Hand case: s_a^2/n_a = 2.5/5 = 0.5, s_b^2/n_b = 4/3;
    # df = (0.5 + 4/3)^2 / (0.5^2/4 + (4/3)^2/2).
    interval = welch_interval([1, 2, 3, 4, 5], [2, 4, 6])
    assert interval.diff == pytest.approx(-1.0)
    assert interval.df == pytest.approx((0.5 + 4 / 3) ** 2 / (0.25 / 4 + (16 / 9) / 2))


def test_paired_interval_by_hand():
    from lunarexp.report.tables import paired_interval

    # differences 1, 2, 3: mean 2, sd 1, se 1/sqrt(3); t(0.975, 2) = 4.3027 (t table)
    # -> 2 +- 4.3027 / sqrt(3) = 2 +- 2.4841.
    interval = paired_interval([3.0, 5.0, 7.0, np.nan], [2.0, 3.0, 4.0, 1.0])
    assert interval.diff == pytest.approx(2.0)
    assert interval.low == pytest.approx(2.0 - 2.4841, abs=1e-4)
    assert interval.high == pytest.approx(2.0 + 2.4841, abs=1e-4)
    assert interval.df == 2
    assert paired_interval([1.0], [2.0]) is None


def test_pairing_removes_the_shared_variation_welch_cannot():
    from lunarexp.report.tables import paired_interval

    rng = np.random.default_rng(0)
    terrain = rng.normal(0.0, 5.0, 20)  # what traversal i's terrain and command do to both
    rigid, soft = terrain + 1.0 + rng.normal(0, 0.1, 20), terrain + rng.normal(0, 0.1, 20)
    paired, welch = paired_interval(rigid, soft), welch_interval(rigid, soft)
    assert paired.low > 0.0 > welch.low  # only the paired test sees the 1.0 difference
