"""The Optuna study's storage: Optuna's RDB storage on the results database itself.

The study lives in the same database as the runs, at the same URL
(``optuna-dashboard <URL>`` shows it); each trial's two ``runs`` rows carry
``study_name`` and ``trial_number``, and the trial carries their ids (user attrs
``run_id_rigid``, ``run_id_soft``), so a trial joins its runs either way.

What is safe where:

- SQLite: a few worker processes on one machine (``--workers`` up to about the core
  count). Optuna's connections get lunarexp's SQLite set-up
  (:func:`lunarexp.db.engine.configure_sqlite`: WAL, the busy timeout), and every Optuna
  transaction takes the write lock up front (``BEGIN IMMEDIATE``), so none fails half-way
  on a lock upgrade; transactions are short (a trial's bookkeeping; training writes one
  iteration at a time).
- Heavy parallelism, or workers on several hosts (SQLite over NFS loses locks):
  PostgreSQL, ``--db postgresql+psycopg://user:pw@host/db``; nothing else changes.
  Optuna creates its tables without guarding against a second process doing the same
  (two jobs starting together on a fresh database: a duplicate ``alembic_version``), so
  opening the storage holds a PostgreSQL advisory lock while Optuna sets up.
"""

from __future__ import annotations

import contextlib
import warnings

import optuna
from sqlalchemy import text
from sqlalchemy.engine import make_url

from lunarexp.db.engine import SQLITE_CONNECT_ARGS, configure_sqlite
from lunarexp.db.migrations import open_db


def open_storage(db_url: str, heartbeat_s: int | None = 60) -> optuna.storages.RDBStorage:
    """Optuna's RDB storage on the results database (see the module docstring).

    ``heartbeat_s``: trial heartbeat period (a trial silent for twice this is failed and
    retried once); None or 0: no heartbeat.
    """
    open_db(db_url).dispose()  # lunarexp schema (and SQLite's folder and WAL mode) first
    sqlite = make_url(db_url).get_backend_name() == "sqlite"
    # Optuna builds its engine from the URL and uses it at once (its tables, its version
    # check), before the set-up below can be installed: pysqlite's timeout covers those.
    engine_kwargs = (
        {"connect_args": dict(SQLITE_CONNECT_ARGS)} if sqlite else {"pool_pre_ping": True}
    )
    heartbeat = {}
    if heartbeat_s:
        heartbeat = {"heartbeat_interval": int(heartbeat_s), "grace_period": 2 * int(heartbeat_s)}
    with warnings.catch_warnings():  # heartbeats are "experimental" since Optuna 2.8
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if heartbeat_s:
            heartbeat["heartbeat_stale_trial_callback"] = (
                optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=1)
            )
        with contextlib.ExitStack() as stack:
            if not sqlite:
                stack.enter_context(_pg_setup_lock(db_url))
            storage = optuna.storages.RDBStorage(db_url, engine_kwargs=engine_kwargs, **heartbeat)
    if sqlite:
        configure_sqlite(storage.engine, write_lock_up_front=True)
    return storage


# PostgreSQL advisory lock key serializing Optuna's table set-up (lunarexp's schema has its own).
_PG_OPTUNA_SETUP_LOCK = 0x1A4A_E791


@contextlib.contextmanager
def _pg_setup_lock(db_url: str):
    """Hold a session advisory lock on the database at ``db_url`` for the ``with`` block."""
    engine = open_db(db_url)
    try:
        with engine.connect() as conn:
            conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": _PG_OPTUNA_SETUP_LOCK})
            conn.commit()
            try:
                yield
            finally:
                conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": _PG_OPTUNA_SETUP_LOCK})
                conn.commit()
    finally:
        engine.dispose()
