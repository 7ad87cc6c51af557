"""Schema creation, versioning, migration and refusal; engine errors."""

from __future__ import annotations

import numpy as np
import pytest
from sqlalchemy import Integer, insert, inspect, select, text
from sqlalchemy.exc import IntegrityError

from lunarexp.db import (
    SCHEMA_VERSION,
    Evaluation,
    Rollout,
    RolloutMoments,
    Run,
    SchemaError,
    SchemaInfo,
    init_db,
    make_engine,
    open_db,
)
from lunarexp.db.migrations import _V4_COLUMNS
from lunarexp.db.models import LUNAREXP_TABLES, Base
from lunarexp.db.moments import MOMENT_COLUMNS, sample_moments
from lunarexp.db.writes import JOINT_SAMPLE_COLUMNS, bulk_insert, sample_matrix


def test_open_db_creates_every_table_at_the_current_version(db_url):
    engine = open_db(db_url)
    tables = set(inspect(engine).get_table_names())
    assert set(LUNAREXP_TABLES) <= tables
    with engine.connect() as conn:
        assert conn.execute(select(SchemaInfo.version)).scalar_one() == SCHEMA_VERSION
    engine.dispose()


def test_opening_twice_keeps_the_schema(db_url):
    open_db(db_url).dispose()
    engine = open_db(db_url)
    with engine.connect() as conn:
        assert conn.execute(select(SchemaInfo.version)).scalars().all() == [SCHEMA_VERSION]
    engine.dispose()


def test_sqlite_connections_use_wal_busy_timeout_and_foreign_keys(tmp_path):
    engine = open_db(f"sqlite:///{tmp_path / 'a' / 'b' / 'x.db'}")
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() == 30_000
        assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1
        assert conn.exec_driver_sql("PRAGMA synchronous").scalar() == 1  # NORMAL
    engine.dispose()


def test_older_database_is_migrated_by_the_registered_steps(db_url):
    # A fake version-0 database: today's schema minus runs.trial_number, which the
    # test-registered migration 0 -> 1 adds back.
    engine = open_db(db_url)
    with engine.begin() as conn:
        conn.execute(text("DROP INDEX ix_runs_study"))
        conn.execute(text("ALTER TABLE runs DROP COLUMN trial_number"))
        conn.execute(SchemaInfo.__table__.update().values(version=0))
    assert "trial_number" not in {c["name"] for c in inspect(engine).get_columns("runs")}

    applied = []

    def add_trial_number(conn):
        applied.append(0)
        conn.execute(text("ALTER TABLE runs ADD COLUMN trial_number INTEGER"))
        conn.execute(text("CREATE INDEX ix_runs_study ON runs (study_name, trial_number)"))

    assert init_db(engine, target_version=1, migrations={0: add_trial_number}) == 1
    assert applied == [0]
    columns = {c["name"]: c for c in inspect(engine).get_columns("runs")}
    assert isinstance(columns["trial_number"]["type"], Integer)
    with engine.connect() as conn:
        assert conn.execute(select(SchemaInfo.version)).scalar_one() == 1
    init_db(engine, target_version=1, migrations={0: add_trial_number})
    assert applied == [0], "a current database is not migrated again"
    engine.dispose()


def test_migration_with_a_missing_step_is_refused(db_url):
    engine = open_db(db_url)
    with pytest.raises(SchemaError, match=f"no migration from schema version {SCHEMA_VERSION}"):
        init_db(engine, target_version=SCHEMA_VERSION + 1, migrations={})
    engine.dispose()


def test_newer_database_is_refused_with_upgrade_advice(db_url):
    engine = open_db(db_url)
    with engine.begin() as conn:
        conn.execute(SchemaInfo.__table__.update().values(version=SCHEMA_VERSION + 1))
    with pytest.raises(SchemaError, match="upgrade lunarexp"):
        init_db(engine)
    engine.dispose()


def test_lunarexp_like_tables_without_schema_info_are_refused(db_url):
    engine = make_engine(db_url)
    with engine.begin() as conn:
        conn.execute(text("CREATE TABLE runs (id INTEGER PRIMARY KEY, name VARCHAR(10))"))
    with pytest.raises(SchemaError, match="no schema_info"):
        init_db(engine)
    assert "schema_info" not in inspect(engine).get_table_names()
    engine.dispose()


def test_unrelated_tables_do_not_block_schema_creation(db_url):
    engine = make_engine(db_url)
    with engine.begin() as conn:
        conn.execute(text("CREATE TABLE notes (id INTEGER PRIMARY KEY)"))
    assert init_db(engine) == SCHEMA_VERSION
    engine.dispose()


@pytest.mark.parametrize("url", ["not a url", "nosuchdialect://x/y"])
def test_bad_url_error_names_the_url(url):
    with pytest.raises(ValueError, match=repr(url).replace("(", r"\(")):
        make_engine(url)


def test_metadata_tables_are_the_documented_interface():
    assert set(Base.metadata.tables) == {
        "schema_info",
        "runs",
        "train_iterations",
        "train_reward_terms",
        "rollouts",
        "joint_samples",
        "foot_samples",
        "rollout_moments",
        "evaluations",
    }
    assert "index" in Base.metadata.tables["rollouts"].c


def _version_1_database(db_url, create_v4_schema):
    """The version-1 schema (today's tables but rollout_moments) with one run: rollout 0
    with random joint samples (NaNs in each float column), rollout 1 with none."""
    engine = make_engine(db_url)
    rng = np.random.default_rng(3)
    n = 40 * 12
    samples = {
        "step": np.repeat(np.arange(40), 12),
        "joint": np.tile(np.array([f"j{i:02d}" for i in range(12)], dtype=object), 40),
        "joint_kind": np.tile(np.array(["yaw", "pitch", "knee"] * 4, dtype=object), 40),
        **{
            name: rng.normal(0.5, 1.0, n)
            for name in ("torque_nm", "qdot_rad_s", "power_mech_w", "power_loss_w")
        },
    }
    for name in ("torque_nm", "power_mech_w", "power_loss_w"):
        samples[name][rng.random(n) < 0.05] = np.nan
    with engine.begin() as conn:
        create_v4_schema(conn, version=1, without=("rollout_moments",))
        conn.execute(text("ALTER TABLE rollouts DROP COLUMN diverged"))  # added in version 3
        for table, columns in _V4_COLUMNS.items():  # added in version 4
            for name, _ in columns:
                conn.execute(text(f"ALTER TABLE {table} DROP COLUMN {name}"))
        run_id = conn.execute(
            insert(Run.__table__).returning(Run.__table__.c.id),
            [
                {
                    "config_hash": "v1".ljust(64, "0"),
                    "contact": "rigid",
                    "seed": 0,
                    "status": "completed",
                    "config": {"contact": {"physics_hz": 400.0}},
                }
            ],
        ).scalar_one()
        ids = [
            conn.execute(
                text(
                    'INSERT INTO rollouts (run_id, scenario, "index", created_at) '
                    "VALUES (:r, 'slow', :i, CURRENT_TIMESTAMP) RETURNING id"
                ),
                {"r": run_id, "i": i},
            ).scalar_one()
            for i in range(2)
        ]
        v1_columns = tuple(
            c for c in JOINT_SAMPLE_COLUMNS if c[0] not in dict(_V4_COLUMNS["joint_samples"])
        )
        bulk_insert(
            conn,
            "joint_samples",
            ids[0],
            v1_columns,
            sample_matrix(samples, v1_columns, "joint_samples"),
        )
    return engine, ids, samples


def test_version_1_database_migrates_to_2_with_moments_of_its_samples(db_url, create_v4_schema):
    engine, (with_samples, without_samples), samples = _version_1_database(db_url, create_v4_schema)
    assert "rollout_moments" not in inspect(engine).get_table_names()

    assert init_db(engine) == SCHEMA_VERSION
    with engine.connect() as conn:
        assert conn.execute(select(SchemaInfo.version)).scalar_one() == SCHEMA_VERSION
        got = conn.execute(select(RolloutMoments.__table__)).mappings().all()
    assert [row["rollout_id"] for row in got] == [with_samples], (
        f"one row per rollout with joint samples; {without_samples} has none"
    )
    expected = sample_moments(samples)
    assert {k: got[0][k] for k in MOMENT_COLUMNS} == pytest.approx(expected, rel=1e-9)
    assert expected["abs_torque_n"] < 480, "the NaN samples are not counted"

    reflected = inspect(engine).get_columns("rollout_moments")
    declared = RolloutMoments.__table__.columns
    assert [c["name"] for c in reflected] == [c.name for c in declared]
    for got_column, column in zip(reflected, declared, strict=True):
        assert isinstance(got_column["type"], type(column.type)), column.name
        assert got_column["nullable"] == column.nullable, column.name
    engine.dispose()


def test_version_1_database_migrates_through_8_leaving_unrecorded_columns_null(
    db_url, create_v4_schema
):
    engine, ids, _ = _version_1_database(db_url, create_v4_schema)
    assert "diverged" not in {c["name"] for c in inspect(engine).get_columns("rollouts")}
    assert "start_x_m" not in {c["name"] for c in inspect(engine).get_columns("rollouts")}
    assert init_db(engine) == SCHEMA_VERSION == 8
    rollouts = Rollout.__table__.c
    with engine.connect() as conn:
        rows = conn.execute(
            select(
                rollouts.diverged, rollouts.start_x_m, rollouts.friction, rollouts.power_sampling
            ).order_by(rollouts.id)
        ).all()
        assert [tuple(r) for r in rows] == [(None, None, None, None)] * 2
        samples = conn.execute(text("SELECT COUNT(*), COUNT(torque_abs_max_nm) FROM joint_samples"))
        assert tuple(samples.one()) == (480, 0)
        # version 6: the machine of a run recorded before it is not known
        assert conn.execute(select(Run.__table__.c.machine)).scalars().all() == [None]
        # version 7: a run recorded before trained at its contact's physics rate
        assert conn.execute(select(Run.__table__.c.train_physics_hz)).scalars().all() == [400.0]
    for table in ("runs", "rollouts", "joint_samples", "foot_samples"):
        reflected = {c["name"] for c in inspect(engine).get_columns(table)}
        assert reflected == {c.name for c in Base.metadata.tables[table].columns}, table
    engine.dispose()


def _version_4_database(db_url, create_v4_schema):
    """A schema-4 database with three runs: 1 completed with rollouts slow/0 (10 joint
    samples) and slow/1, 2 failed during its evaluation with rollout slow/0, 3 completed
    with no rollouts (trained with no evaluation traversals)."""
    engine = make_engine(db_url)
    runs = Run.__table__
    with engine.begin() as conn:
        create_v4_schema(conn)
        run_ids = [
            conn.execute(
                insert(runs).returning(runs.c.id),
                [
                    {
                        "config_hash": f"v4-{k}".ljust(64, "0"),
                        "contact": contact,
                        "seed": 0,
                        "status": status,
                        "config": {"seed": 0, "contact": {"name": contact}},
                        "code_version": f"c{k}",
                    }
                ],
            ).scalar_one()
            for k, (contact, status) in enumerate(
                [("rigid", "completed"), ("soft", "failed"), ("rigid", "completed")]
            )
        ]
        rollout_ids = [
            conn.execute(
                text(
                    'INSERT INTO rollouts (run_id, scenario, "index", created_at) '
                    "VALUES (:r, 'slow', :i, :t) RETURNING id"
                ),
                {"r": run_ids[r], "i": i, "t": f"2024-01-0{1 + r + i} 00:00:00"},
            ).scalar_one()
            for r, i in ((0, 0), (0, 1), (1, 0))
        ]
        samples = {
            "step": np.arange(10),
            "joint": np.full(10, "j00", dtype=object),
            "joint_kind": np.full(10, "yaw", dtype=object),
        }
        bulk_insert(
            conn,
            "joint_samples",
            rollout_ids[0],
            JOINT_SAMPLE_COLUMNS,
            sample_matrix(samples, JOINT_SAMPLE_COLUMNS, "joint_samples"),
        )
    return engine, run_ids, rollout_ids


def test_version_4_database_migrates_to_5_with_a_home_evaluation_per_run_with_rollouts(
    db_url, create_v4_schema
):
    engine, (done, failed, empty), (r0, r1, r2) = _version_4_database(db_url, create_v4_schema)
    assert init_db(engine) == SCHEMA_VERSION == 8
    evaluations = Evaluation.__table__.c
    rollouts = Rollout.__table__.c
    with engine.connect() as conn:
        got = (
            conn.execute(select(Evaluation.__table__).order_by(evaluations.policy_run_id))
            .mappings()
            .all()
        )
        owner = dict(conn.execute(select(rollouts.id, rollouts.evaluation_id)).all())
        samples = conn.execute(
            text("SELECT COUNT(*) FROM joint_samples WHERE rollout_id = :r"), {"r": r0}
        ).scalar_one()
    assert [e["policy_run_id"] for e in got] == [done, failed], "none for a run without rollouts"
    home_done, home_failed = got
    assert home_done["home"] and home_failed["home"]
    assert home_done["eval_config_hash"] == "v4-0".ljust(64, "0"), "the run's own config hash"
    assert home_done["eval_config"] == {"seed": 0, "contact": {"name": "rigid"}}
    assert (home_done["contact"], home_done["status"], home_done["error"]) == (
        "rigid",
        "completed",
        None,
    )
    assert home_done["overrides"] == [] and home_done["code_version"] == "c0"
    assert home_done["started_at"].day == 1 and home_done["finished_at"].day == 2, (
        "the times of its first and last rollout"
    )
    assert home_failed["status"] == "failed" and "failed" in home_failed["error"]
    assert owner == {r0: home_done["id"], r1: home_done["id"], r2: home_failed["id"]}
    assert samples == 10, "rebuilding rollouts (SQLite) keeps the samples that point at it"
    with engine.connect() as conn:  # version 8: the views show the completed run's rollouts
        for view in ("home_rollouts", "evaluation_rollouts"):
            rows = conn.execute(text(f"SELECT rollout_id, run_id, contact FROM {view}")).all()
            assert sorted(tuple(r) for r in rows) == [(r0, done, "rigid"), (r1, done, "rigid")]
    with engine.begin() as conn:  # and they still point at it: deleting it cascades
        conn.execute(Rollout.__table__.delete().where(rollouts.id == r0))
        assert conn.execute(text("SELECT COUNT(*) FROM joint_samples")).scalar_one() == 0
    for table in ("rollouts", "evaluations"):
        reflected = {c["name"] for c in inspect(engine).get_columns(table)}
        assert reflected == {c.name for c in Base.metadata.tables[table].columns}, table
    engine.dispose()


def test_migrated_rollouts_are_unique_per_evaluation_not_per_run(db_url, create_v4_schema):
    engine, (done, _, _), _ = _version_4_database(db_url, create_v4_schema)
    init_db(engine)
    with engine.begin() as conn:
        other = conn.execute(
            insert(Evaluation.__table__).returning(Evaluation.__table__.c.id),
            [
                {
                    "policy_run_id": done,
                    "eval_config": {},
                    "eval_config_hash": "x" * 64,
                    "contact": "soft",
                    "home": False,
                    "status": "running",
                }
            ],
        ).scalar_one()
        conn.execute(
            insert(Rollout.__table__),
            [{"run_id": done, "scenario": "slow", "index": 0, "evaluation_id": other}],
        )
    with pytest.raises(IntegrityError), engine.begin() as conn:
        conn.execute(
            insert(Rollout.__table__),
            [{"run_id": done, "scenario": "slow", "index": 0, "evaluation_id": other}],
        )
    with pytest.raises(IntegrityError), engine.begin() as conn:
        conn.execute(
            insert(Evaluation.__table__),
            [
                {
                    "policy_run_id": done,
                    "eval_config": {},
                    "eval_config_hash": "y" * 64,
                    "contact": "soft",
                    "home": True,
                    "status": "running",
                }
            ],
        )
    engine.dispose()
