"""Fixtures for the database tests: every test runs on SQLite and on PostgreSQL.

PostgreSQL needs LUNAREXP_TEST_PG_URL (``eval "$(bash .ci/postgres.sh)"``); without it
those cases skip. Each test gets its own fresh database (a file, or a new PostgreSQL
database from the shared ``pg_url`` fixture in tests/conftest.py).
"""

from __future__ import annotations

import pytest

from lunarexp.db import open_db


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
