"""Fixtures for the database tests: every test runs on SQLite and on PostgreSQL.

PostgreSQL needs LUNAREXP_TEST_PG_URL (``eval "$(bash .ci/postgres.sh)"``); without it
those cases skip. Each test gets its own fresh database (a file, or a new PostgreSQL
database from the shared ``pg_url`` fixture in tests/conftest.py).
"""

from __future__ import annotations

import pytest
from sqlalchemy import Connection, text

from lunarexp.db import open_db
from lunarexp.db.models import Base, SchemaInfo


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request, tmp_path):
    """URL of an empty database of the parametrised backend."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'db' / 'lunarexp.db'}"
    return request.getfixturevalue("pg_url")


@pytest.fixture
def engine(db_url):
    """An engine on a freshly created current schema."""
    engine = open_db(db_url)
    yield engine
    engine.dispose()


# A schema-4 database: every table as today except ``evaluations`` (new in 5) and ``rollouts``,
# whose version-4 DDL is spelled out: it had no ``evaluation_id`` and was unique per (run,
# scenario, index), a constraint SQLite cannot drop, so it is not today's model minus a column.
_ID = {"sqlite": "INTEGER NOT NULL", "postgresql": "SERIAL NOT NULL"}
_TIME = {"sqlite": "DATETIME", "postgresql": "TIMESTAMP WITH TIME ZONE"}

V4_ROLLOUTS = """
    CREATE TABLE rollouts (
        id {id}, run_id INTEGER NOT NULL, scenario VARCHAR(64) NOT NULL,
        "index" INTEGER NOT NULL, eval_seed INTEGER, cmd_vx_m_s FLOAT, cmd_vy_m_s FLOAT,
        cmd_yaw_rate_rad_s FLOAT, duration_s FLOAT, dt_s FLOAT, distance_m FLOAT,
        mech_energy_j FLOAT, total_energy_j FLOAT, mcot FLOAT, tracking_error FLOAT,
        net_tracking_error FLOAT, fell BOOLEAN, diverged BOOLEAN, start_x_m FLOAT,
        start_y_m FLOAT, start_yaw_rad FLOAT, friction FLOAT, path_length_m FLOAT,
        bottomed_fraction FLOAT, power_sampling VARCHAR(16), created_at {time} NOT NULL,
        PRIMARY KEY (id),
        CONSTRAINT uq_rollouts_run_scenario_index UNIQUE (run_id, scenario, "index"),
        FOREIGN KEY (run_id) REFERENCES runs (id) ON DELETE CASCADE
    )
"""


def _create_v4_schema(conn: Connection, *, version: int = 4, without: tuple[str, ...] = ()) -> None:
    """Create the version-4 tables (minus the tables named in ``without``) in ``conn``'s
    transaction and record ``version`` in ``schema_info``."""
    dialect = conn.dialect.name
    tables = [t for t in Base.metadata.sorted_tables if t.name not in ("evaluations", *without)]
    for table in tables:
        if table.name == "rollouts":
            conn.execute(text(V4_ROLLOUTS.format(id=_ID[dialect], time=_TIME[dialect])))
        else:
            table.create(conn)
    if "runs" not in without:
        conn.execute(text("ALTER TABLE runs DROP COLUMN machine"))  # added in version 6
        conn.execute(text("ALTER TABLE runs DROP COLUMN train_physics_hz"))  # version 7
    conn.execute(SchemaInfo.__table__.insert().values(version=version))


@pytest.fixture
def create_v4_schema():
    """``create_v4_schema(conn, version=4, without=())``: the version-4 tables (minus
    those named in ``without``) created in ``conn``'s transaction, ``version`` recorded."""
    return _create_v4_schema
