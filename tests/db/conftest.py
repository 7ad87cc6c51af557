"""Fixtures for the database tests: every test runs on SQLite and on PostgreSQL.

PostgreSQL needs LUNAREXP_TEST_PG_URL (``eval "$(bash .ci/postgres.sh)"``); without it
those cases skip. Each test gets its own fresh database (a file, or a new PostgreSQL
database created from the URL's server and dropped afterwards).
"""

from __future__ import annotations

import os
import uuid

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from lunarexp.db import open_db

PG_ENV = "LUNAREXP_TEST_PG_URL"


@pytest.fixture(params=["sqlite", "postgresql"])
def db_url(request, tmp_path):
    """URL of an empty database of the parametrised backend."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'db' / 'lunarexp.db'}"
        return
    base = os.environ.get(PG_ENV)
    if not base:
        pytest.skip(f"{PG_ENV} is unset; run: eval \"$(bash .ci/postgres.sh)\"")
    name = f"lunarexp_t_{uuid.uuid4().hex[:12]}"
    admin = create_engine(base, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield make_url(base).set(database=name).render_as_string(hide_password=False)
    finally:
        with admin.connect() as conn:
            conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@pytest.fixture
def engine(db_url):
    """An engine on a freshly created current schema."""
    engine = open_db(db_url)
    yield engine
    engine.dispose()
