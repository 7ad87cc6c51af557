"""Fixtures shared by every test folder."""

from __future__ import annotations

import os
import time
import uuid

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

PG_ENV = "LUNAREXP_TEST_PG_URL"


@pytest.fixture
def pg_url():
    """URL of a fresh PostgreSQL database, dropped afterwards. Skips, saying how to start
    the server, when LUNAREXP_TEST_PG_URL is unset (``eval "$(bash .ci/postgres.sh)"``)."""
    yield from _fresh_pg_database()


@pytest.fixture(scope="module")
def pg_module_url():
    """Like ``pg_url``, one database for all tests of a module: for a costly setup (a whole
    sweep) whose result several tests examine."""
    yield from _fresh_pg_database()


def _fresh_pg_database():
    base = os.environ.get(PG_ENV)
    if not base:
        pytest.skip(f'{PG_ENV} is unset; run: eval "$(bash .ci/postgres.sh)"')
    name = f"lunarexp_t_{uuid.uuid4().hex[:12]}"
    admin = create_engine(base, isolation_level="AUTOCOMMIT")
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield make_url(base).set(database=name).render_as_string(hide_password=False)
    finally:
        _drop_database(admin, name)
        admin.dispose()


def _drop_database(admin, name: str, attempts: int = 20) -> None:
    """DROP DATABASE ... WITH (FORCE), retried: an autovacuum worker that PostgreSQL started
    on the fresh database belongs to the superuser, and the test role may not terminate it
    (InsufficientPrivilege); it finishes within moments."""
    from sqlalchemy.exc import ProgrammingError

    for attempt in range(attempts):
        try:
            with admin.connect() as conn:
                conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
            return
        except ProgrammingError as exc:
            if "InsufficientPrivilege" not in type(exc.orig).__name__ or attempt == attempts - 1:
                raise
            time.sleep(0.25)
