"""The study's Optuna storage shares lunarexp's SQLite set-up (WAL, busy timeout), and
each of its transactions takes the write lock when it begins, so that none fails half-way
upgrading a read lock while another worker writes."""

from __future__ import annotations

import sqlite3

import pytest
from sqlalchemy import text

from lunarexp.db.engine import SQLITE_BUSY_TIMEOUT_MS
from lunarexp.tune.storage import open_storage


def test_optuna_sqlite_connections_use_wal_and_the_engines_busy_timeout(db_url):
    storage = open_storage(db_url, heartbeat_s=None)
    with storage.engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA busy_timeout").scalar() == SQLITE_BUSY_TIMEOUT_MS
    storage.engine.dispose()


def test_an_optuna_session_that_only_reads_holds_the_write_lock(db_url):
    storage = open_storage(db_url, heartbeat_s=None)
    session = storage.scoped_session()
    session.execute(text("SELECT 1"))  # a deferred BEGIN would hold no lock after this
    other = sqlite3.connect(db_url.removeprefix("sqlite:///"), timeout=0, isolation_level=None)
    try:
        with pytest.raises(sqlite3.OperationalError, match="locked"):
            other.execute("BEGIN IMMEDIATE")
        session.rollback()
        other.execute("BEGIN IMMEDIATE")  # released with the session's transaction
        other.execute("ROLLBACK")
    finally:
        other.close()
        session.close()
        storage.engine.dispose()
