"""Engines for the lunarexp record: SQLite by default, PostgreSQL by URL, one code path.

SQLite is tuned for several processes writing one file: WAL journal (readers never block
the writer), ``busy_timeout`` 30 s, ``synchronous=NORMAL`` (durable at checkpoints, safe
against corruption), foreign keys on. Write transactions go through :func:`begin_write`,
which on SQLite takes the write lock up front (``BEGIN IMMEDIATE``) so a transaction
never fails half-way upgrading a read lock; keep them short. :func:`with_retry` re-runs a
transaction that still lost a lock or a serialization race. The schema and its
migrations: :mod:`lunarexp.db.migrations`.
"""

from __future__ import annotations

import random
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

from sqlalchemy import Connection, Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError, DBAPIError, NoSuchModuleError, OperationalError

SQLITE_BUSY_TIMEOUT_MS = 30_000
SQLITE_CONNECT_ARGS = {"timeout": SQLITE_BUSY_TIMEOUT_MS / 1000}
"""pysqlite's own lock wait, for the statements a connection runs before the set-up."""
_WRITE_OPTION = "lunarexp_write"

T = TypeVar("T")


def make_engine(url: str) -> Engine:
    """An engine for ``url`` (``sqlite:///path.db`` or ``postgresql+psycopg://...``).

    For a SQLite file the parent folder is created. Raises ``ValueError`` naming the URL
    when it cannot be parsed or names no installed driver.
    """
    try:
        parsed = make_url(url)
    except ArgumentError as exc:
        raise ValueError(f"not a database URL: {url!r} ({exc})") from exc
    try:
        if parsed.get_backend_name() == "sqlite":
            return _make_sqlite_engine(parsed)
        return create_engine(parsed, pool_pre_ping=True)
    except (NoSuchModuleError, ImportError) as exc:
        raise ValueError(
            f"no database driver for URL {url!r} ({exc}); "
            "use sqlite:///path/to/file.db or postgresql+psycopg://user:pw@host/db"
        ) from exc


def _make_sqlite_engine(parsed) -> Engine:
    database = parsed.database
    if database and database != ":memory:" and not database.startswith("file:"):
        Path(database).expanduser().parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(parsed, connect_args=SQLITE_CONNECT_ARGS)
    configure_sqlite(engine)
    return engine


def configure_sqlite(engine: Engine, *, write_lock_up_front: bool = False) -> None:
    """Give every connection of a SQLite ``engine`` lunarexp's set-up (module docstring).

    For engines made elsewhere too: Optuna's storage builds its own from a URL. Connections
    already pooled are dropped, so none goes on without the set-up. ``write_lock_up_front``
    makes every transaction ``BEGIN IMMEDIATE``, as :func:`begin_write` does for one, for
    code that cannot ask for it per transaction; it costs nothing when the transactions
    are short.
    """

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection, _record) -> None:
        # Let SQLAlchemy's "begin" event own BEGIN (pysqlite's implicit one is deferred
        # and cannot be made IMMEDIATE per transaction).
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        cursor.execute(f"PRAGMA busy_timeout = {SQLITE_BUSY_TIMEOUT_MS}")
        cursor.execute("PRAGMA journal_mode = WAL")
        cursor.execute("PRAGMA synchronous = NORMAL")
        cursor.execute("PRAGMA foreign_keys = ON")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn: Connection) -> None:
        write = conn.get_execution_options().get(_WRITE_OPTION, False)
        conn.exec_driver_sql("BEGIN IMMEDIATE" if write else "BEGIN")

    if write_lock_up_front:
        engine.update_execution_options(**{_WRITE_OPTION: True})
    engine.dispose()


@contextmanager
def begin_write(engine: Engine) -> Iterator[Connection]:
    """A connection in a write transaction, committed on exit, rolled back on error.

    On SQLite the write lock is taken at BEGIN (waiting up to the busy timeout), so
    read-then-write logic inside cannot deadlock with another writer.
    """
    with engine.connect() as conn:
        conn = conn.execution_options(**{_WRITE_OPTION: True})
        with conn.begin():
            yield conn


def is_retryable(exc: BaseException) -> bool:
    """True for lock contention and serialization failures worth retrying."""
    if not isinstance(exc, DBAPIError):
        return False
    sqlstate = getattr(exc.orig, "sqlstate", None)
    if sqlstate in ("40001", "40P01", "55P03"):  # serialization, deadlock, lock not available
        return True
    message = str(exc.orig).lower()
    return isinstance(exc, OperationalError) and (
        "database is locked" in message or "database is busy" in message
    )


def with_retry(
    fn: Callable[[], T],
    *,
    attempts: int = 8,
    base_delay_s: float = 0.05,
    max_delay_s: float = 2.0,
) -> T:
    """Call ``fn()``; on a retryable error (see :func:`is_retryable`) call it again.

    Backoff is exponential with full jitter: attempt k sleeps uniform(0, min(max_delay_s,
    base_delay_s * 2**k)). ``fn`` must be a whole transaction so a retry repeats all of it.
    The last error is raised after ``attempts`` calls.
    """
    for attempt in range(attempts):
        try:
            return fn()
        except DBAPIError as exc:
            if attempt == attempts - 1 or not is_retryable(exc):
                raise
            time.sleep(random.uniform(0.0, min(max_delay_s, base_delay_s * 2**attempt)))
    raise AssertionError("unreachable")


def retrying(fn: Callable[..., T]) -> Callable[..., T]:
    """Decorator form of :func:`with_retry` with its default policy."""

    def wrapper(*args, **kwargs) -> T:
        return with_retry(lambda: fn(*args, **kwargs))

    wrapper.__name__ = fn.__name__
    wrapper.__qualname__ = fn.__qualname__
    wrapper.__doc__ = fn.__doc__
    return wrapper
