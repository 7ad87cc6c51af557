"""Schema creation, versioning, migration and refusal; engine errors."""

from __future__ import annotations

import pytest
from sqlalchemy import Integer, inspect, select, text

from lunarexp.db import SCHEMA_VERSION, SchemaError, SchemaInfo, init_db, make_engine, open_db
from lunarexp.db.models import LUNAREXP_TABLES, Base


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
    with pytest.raises(SchemaError, match="no migration from schema version 1"):
        init_db(engine, target_version=2, migrations={})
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
        "schema_info", "runs", "train_iterations", "train_reward_terms",
        "rollouts", "joint_samples", "foot_samples",
    }
    assert "index" in Base.metadata.tables["rollouts"].c
