"""Claiming rows atomically: the one protocol of runs and evaluations.

A row of a claimed table (``runs``, ``evaluations``: :class:`lunarexp.db.models.ClaimColumns`)
is worked on by one process at a time, its owner (host, pid). :meth:`ClaimRegistry._resolve`
decides, for a process about to do the work of a key, whether to reuse a finished row
("cached"), start one ("new"), take over an unfinished one ("resume") or leave it to the
live process that owns it ("wait"). Claims are atomic across processes and hosts: inserts
rely on the table's unique key and status changes are compare-and-swap updates
(``UPDATE ... WHERE id = ? AND status = ?`` checked by rowcount).

Owner liveness: on this host, the owner is alive while its pid exists and started at the
recorded time (guards against pid reuse, Linux only); on another host, while its
heartbeat is younger than ``stale_after_s``. Claims, heartbeats and finishes are stamped
with the database server's clock, and heartbeat ages are measured against it
(:mod:`lunarexp.db.server_clock`): the hosts' own clocks do not matter.

The owner's side of a claim is :meth:`ClaimRegistry.claimed`: heartbeats while the work
runs, then the row marked completed, interrupted or failed.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import os
import socket
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from typing import Any, ClassVar, Generic, Literal, TypeVar

from sqlalchemy import Connection, Engine, Table, insert, select, update
from sqlalchemy.exc import IntegrityError

from lunarexp.db.engine import begin_write, with_retry
from lunarexp.db.server_clock import read_server_now, server_now
from lunarexp.signals import as_interrupted

log = logging.getLogger(__name__)

Action = Literal["cached", "new", "resume", "wait"]
DEFAULT_STALE_AFTER_S = 120.0


class LostClaimError(RuntimeError):
    """This process no longer owns the row (run, evaluation) it tried to update."""


@dataclass(frozen=True)
class ClaimRecord:
    """The claim columns of a detached row snapshot (see
    :class:`lunarexp.db.models.ClaimColumns`); a table's record adds its own."""

    id: int
    status: str
    host: str | None
    pid: int | None
    pid_start_ticks: int | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None
    error: str | None


R = TypeVar("R", bound=ClaimRecord)


@dataclass(frozen=True)
class Resolution(Generic[R]):
    """The outcome of a registry's ``resolve``: what to do with ``record``; ``reason``
    says why, for logs."""

    action: Action
    record: R
    reason: str = ""


def process_start_ticks(pid: int) -> int | None:
    """Start time of ``pid`` in clock ticks after boot (``/proc/<pid>/stat`` field 22).

    None where /proc is absent or the process is gone.
    """
    try:
        with open(f"/proc/{pid}/stat", "rb") as f:
            stat = f.read()
    except OSError:
        return None
    # The command name (field 2) may contain spaces; fields after it follow the last ")".
    fields = stat[stat.rfind(b")") + 2 :].split()
    return int(fields[19])


def pid_alive(pid: int, start_ticks: int | None) -> bool:
    """True if ``pid`` runs on this host and, when known, started at ``start_ticks``."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass
    if start_ticks is None:
        return True
    current = process_start_ticks(pid)
    return current is None or current == start_ticks


def failure_text(exc: BaseException) -> str:
    """How a failure is recorded by default: the exception and its traceback (20 frames)."""
    return f"{type(exc).__name__}: {exc}\n{''.join(traceback.format_exception(exc, limit=20))}"


class ClaimRegistry(Generic[R]):
    """Rows of ``table``, seen from one process (``host``, ``pid``).

    A table's registry sets ``table``, ``key`` (the columns of its unique key, which
    ``find`` and ``_resolve`` take in order), ``record`` (its row snapshot) and ``noun``
    (for messages), and adds to the protocol through the ``_inserted``, ``_claim_values``,
    ``_claimed`` and ``_finished`` hooks.
    """

    table: ClassVar[Table]
    key: ClassVar[tuple[str, ...]]
    record: ClassVar[type]
    noun: ClassVar[str]

    def __init__(
        self,
        engine: Engine,
        *,
        stale_after_s: float = DEFAULT_STALE_AFTER_S,
        host: str | None = None,
        pid: int | None = None,
    ) -> None:
        self.engine = engine
        self.stale_after_s = stale_after_s
        self.host = host or socket.gethostname()
        self.pid = pid or os.getpid()
        self._pid_start_ticks = process_start_ticks(self.pid)

    # ---------------------------------------------------------------- resolve
    def _resolve(
        self,
        key: tuple[Any, ...],
        claim: dict[str, Any],
        force: bool,
        what: str,
        created: dict[str, Any] | None = None,
        **hook_args: Any,
    ) -> Resolution[R]:
        """Decide what this process does with the row of ``key``; claim it if it is ours.

        - completed, not ``force``: "cached", nothing changes;
        - completed, ``force``: claimed as a rerun: "new";
        - running with a live owner: "wait" (see :meth:`wait_for`);
        - running with a dead owner: marked failed, then as below;
        - failed / interrupted / pending: claimed: "resume";
        - absent: inserted as running with ``claim`` and ``created``: "new".
        A claim sets ``claim``, status running, this host/pid, started_at and heartbeat_at
        (and what the hooks add; ``hook_args`` are passed to them). ``what`` names the row
        in the error raised when the row's state kept changing.
        """
        for _ in range(20):
            try:
                resolution = with_retry(
                    lambda: self._resolve_once(key, claim, force, created or {}, hook_args)
                )
            except IntegrityError:
                continue  # another process inserted the same key first; look again
            if resolution is not None:
                return resolution
        raise RuntimeError(f"could not resolve {what}: state kept changing")

    def _resolve_once(
        self,
        key: tuple[Any, ...],
        claim: dict[str, Any],
        force: bool,
        created: dict[str, Any],
        hook_args: dict[str, Any],
    ) -> Resolution[R] | None:
        """One attempt in one transaction; None means "state changed, try again"."""
        table = self.table
        with begin_write(self.engine) as conn:
            row = self._find(conn, *key)
            if row is None:
                row_id = conn.execute(
                    insert(table)
                    .values(
                        **claim,
                        **created,
                        **self._owner(),
                        **dict(zip(self.key, key, strict=True)),
                        status="running",
                        created_at=server_now(),
                    )
                    .returning(table.c.id)
                ).scalar_one()
                self._inserted(conn, row_id, key, **hook_args)
                return Resolution(
                    "new", self._get(conn, row_id), f"no {self.noun} with this config"
                )
            if row.status == "completed":
                if not force:
                    return Resolution("cached", row, "completed before")
                return self._claim(conn, row, claim, "new", "forced rerun", hook_args)
            if row.status == "running":
                dead_reason = self._dead_reason(row, read_server_now(conn), self.stale_after_s)
                if dead_reason is None:
                    return Resolution("wait", row, f"running in process {row.pid} on {row.host}")
                if not self._mark_failed(conn, row, dead_reason):
                    return None
                row = self._get(conn, row.id)
                return self._claim(conn, row, claim, "resume", dead_reason, hook_args)
            return self._claim(conn, row, claim, "resume", f"was {row.status}", hook_args)

    def _claim(
        self,
        conn: Connection,
        row: R,
        claim: dict[str, Any],
        action: Action,
        reason: str,
        hook_args: dict[str, Any],
    ) -> Resolution[R] | None:
        rerun = row.status == "completed"
        values = {**claim, **self._claim_values(row, rerun, **hook_args)}
        result = conn.execute(
            update(self.table)
            .where(self.table.c.id == row.id, self.table.c.status == row.status)
            .values(**values, **self._owner(), status="running")
        )
        if result.rowcount != 1:
            return None
        self._claimed(conn, row.id, rerun)
        return Resolution(action, self._get(conn, row.id), reason)

    # Hooks: what a table adds to the protocol.
    def _inserted(self, conn: Connection, row_id: int, key: tuple[Any, ...], **hook_args) -> None:
        """After a new row ``row_id`` with ``key`` is inserted by ``_resolve``."""

    def _claim_values(self, row: R, rerun: bool, **hook_args) -> dict[str, Any]:
        """Column values a claim of ``row`` sets besides the claim's (``rerun``: a forced
        rerun of a completed row)."""
        return {}

    def _claimed(self, conn: Connection, row_id: int, rerun: bool) -> None:
        """After an existing row is claimed, in the claim's transaction."""

    def _finished(self, conn: Connection, row_id: int, status: str) -> None:
        """After the owner marks its row ``status``, in that update's transaction."""

    def _owner(self) -> dict[str, Any]:
        return {
            "host": self.host,
            "pid": self.pid,
            "pid_start_ticks": self._pid_start_ticks,
            "started_at": server_now(),
            "heartbeat_at": server_now(),
        }

    def _dead_reason(self, row: R, now: datetime, stale_after_s: float) -> str | None:
        """Why the owner of a running row is dead, or None while it is alive (``now``: the
        database server's time, the clock the heartbeat was stamped with)."""
        if row.host == self.host and row.pid is not None:
            if pid_alive(row.pid, row.pid_start_ticks):
                return None
            return f"process {row.pid} on host {row.host} is gone"
        heartbeat = row.heartbeat_at or row.started_at or row.created_at
        age_s = (now - heartbeat).total_seconds()
        if age_s <= stale_after_s:
            return None
        return (
            f"heartbeat of process {row.pid} on host {row.host} is {age_s:.0f} s old "
            f"(stale after {stale_after_s:.0f} s)"
        )

    def _mark_failed(self, conn: Connection, row: R, error: str) -> bool:
        c = self.table.c
        result = conn.execute(
            update(self.table)
            .where(c.id == row.id, c.status == "running", c.host == row.host, c.pid == row.pid)
            .values(status="failed", error=error, finished_at=server_now())
        )
        if result.rowcount == 1:
            log.warning("%s %d marked failed: %s", self.noun, row.id, error)
        return result.rowcount == 1

    # ---------------------------------------------------------------- owner updates
    def claimed(
        self, row_id: int, *, failure: Callable[[BaseException], str] = failure_text
    ) -> Claim:
        """The owner's side of the claim of ``row_id``: a :class:`Claim` (``with
        registry.claimed(row_id): ...``)."""
        return Claim(self, row_id, failure=failure)

    def heartbeat(self, row_id: int) -> bool:
        """Refresh heartbeat_at of a row this process owns; False if it lost the claim."""
        return self._update_owned(row_id, {"heartbeat_at": server_now()}, running_only=True)

    def complete(self, row_id: int) -> None:
        """Mark the row completed (it is then "cached" for later resolves)."""
        self._finish(row_id, "completed", None)

    def fail(self, row_id: int, error: str) -> None:
        """Mark the row failed with ``error`` (a later resolve resumes it)."""
        self._finish(row_id, "failed", error)

    def interrupt(self, row_id: int, reason: str | None = None) -> None:
        """Mark the row interrupted, e.g. on Ctrl-C, ``scancel`` or a SLURM time limit;
        ``reason`` (who stopped it, how far it got) is kept as its error."""
        self._finish(row_id, "interrupted", reason)

    def _finish(self, row_id: int, status: str, error: str | None) -> None:
        values = {
            "status": status,
            "error": error,
            "finished_at": server_now(),
            "heartbeat_at": server_now(),
        }
        then = functools.partial(self._finished, row_id=row_id, status=status)
        self._require(self._update_owned(row_id, values, then=then), row_id)

    def _update_owned(
        self,
        row_id: int,
        values: dict[str, Any],
        *,
        running_only: bool = False,
        then: Callable[[Connection], None] | None = None,
    ) -> bool:
        """Update a row only while this process is its owner (it may have been marked
        failed for a stale heartbeat meanwhile; the owner finishing still wins, unless
        another process has claimed the row since); ``then(conn)`` runs after the update,
        in its transaction."""
        c = self.table.c
        conditions = [c.id == row_id, c.host == self.host, c.pid == self.pid]
        if running_only:
            conditions.append(c.status == "running")

        def run() -> bool:
            with begin_write(self.engine) as conn:
                updated = (
                    conn.execute(update(self.table).where(*conditions).values(**values)).rowcount
                    == 1
                )
                if updated and then is not None:
                    then(conn)
                return updated

        return with_retry(run)

    def _require(self, updated: bool, row_id: int) -> None:
        if not updated:
            raise LostClaimError(
                f"{self.noun} {row_id} is not owned by process {self.pid} on host {self.host} "
                "(absent, or claimed by another process)"
            )

    # ---------------------------------------------------------------- reads
    def get(self, row_id: int) -> R | None:
        """The row with ``row_id``, or None."""
        with self.engine.connect() as conn:
            return self._get(conn, row_id, required=False)

    def find(self, *key: Any) -> R | None:
        """The row with this key (the values of the ``key`` columns, in order), or None."""
        with self.engine.connect() as conn:
            return self._find(conn, *key)

    def wait_for(
        self,
        row_id: int,
        poll_s: float = 2.0,
        *,
        stale_after_s: float | None = None,
        timeout_s: float | None = None,
    ) -> str:
        """Poll until the row leaves "running"; returns its final status.

        A dead owner (see the module docstring; ``stale_after_s`` defaults to the
        registry's) gets the row marked failed, and "failed" is returned. Raises
        ``TimeoutError`` after ``timeout_s`` (None: wait forever).
        """
        stale_after_s = self.stale_after_s if stale_after_s is None else stale_after_s
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            row = self.get(row_id)
            if row is None:
                raise KeyError(f"no {self.noun} with id {row_id}")
            if row.status != "running":
                return row.status
            with self.engine.connect() as conn:
                now = read_server_now(conn)
            reason = self._dead_reason(row, now, stale_after_s)
            if reason is not None:
                # with_retry calls the lambda now, inside this iteration: no late binding
                with_retry(lambda: self._mark_failed_tx(row, reason))  # noqa: B023
                continue
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"{self.noun} {row_id} still running after {timeout_s} s")
            time.sleep(poll_s)

    def _mark_failed_tx(self, row: R, reason: str) -> bool:
        with begin_write(self.engine) as conn:
            return self._mark_failed(conn, row, reason)

    def _find(self, conn: Connection, *key: Any) -> R | None:
        match = [self.table.c[name] == value for name, value in zip(self.key, key, strict=True)]
        return self._one(conn, *match)

    def _get(self, conn: Connection, row_id: int, *, required: bool = True) -> R | None:
        row = self._one(conn, self.table.c.id == row_id)
        if row is None and required:
            raise KeyError(f"no {self.noun} with id {row_id}")
        return row

    def _one(self, conn: Connection, *where: Any) -> R | None:
        row = conn.execute(select(self.table).where(*where)).mappings().first()
        if row is None:
            return None
        return self.record(**{f.name: row[f.name] for f in dataclasses.fields(self.record)})


class Heartbeat:
    """Context manager: a daemon thread refreshes the row's heartbeat every ``period_s``.

    Errors in the thread are logged, not raised (a missed beat only ages the heartbeat).
    ``lost`` turns True when the registry reports that this process lost the claim.
    """

    def __init__(self, registry: ClaimRegistry, row_id: int, period_s: float = 10.0) -> None:
        self.registry = registry
        self.row_id = row_id
        self.period_s = period_s
        self.lost = False
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._loop, name=f"heartbeat-{registry.noun}-{row_id}", daemon=True
        )

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._stop.set()
        self._thread.join(timeout=max(5.0, self.period_s))

    def _loop(self) -> None:
        noun = self.registry.noun
        while not self._stop.wait(self.period_s):
            try:
                if not self.registry.heartbeat(self.row_id):
                    self.lost = True
                    log.error("%s %d: heartbeat found the claim lost", noun, self.row_id)
            except Exception:
                log.exception("%s %d: heartbeat failed", noun, self.row_id)


class Claim(Heartbeat):
    """Context manager around the owner's work on a claimed row: heartbeats while it runs
    (:class:`Heartbeat`), then marks the row completed when the work returns, interrupted
    on a KeyboardInterrupt (Ctrl-C, a stop signal's :class:`lunarexp.signals.RunInterrupted`:
    its text, e.g. ``interrupted by SIGTERM during training of run 3 after 9 iterations;
    checkpoint saved``, is the error) and failed with ``failure(exc)`` on any other
    exception, which then goes on."""

    def __init__(
        self,
        registry: ClaimRegistry,
        row_id: int,
        *,
        failure: Callable[[BaseException], str] = failure_text,
        period_s: float = 10.0,
    ) -> None:
        super().__init__(registry, row_id, period_s)
        self.failure = failure

    def __exit__(self, exc_type: object, exc: BaseException | None, tb: object) -> None:
        super().__exit__(exc_type, exc, tb)
        if exc is None:
            self.registry.complete(self.row_id)
        elif isinstance(exc, KeyboardInterrupt):
            self.registry.interrupt(self.row_id, str(as_interrupted(exc)))
        else:
            self.registry.fail(self.row_id, self.failure(exc))
