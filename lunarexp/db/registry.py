"""The run registry: which config has run, who is running it, and claiming it atomically.

A run is keyed by the sha256 of its resolved config. :meth:`RunRegistry.resolve` decides,
for a process about to train that config, whether to reuse a finished run ("cached"),
start one ("new"), take over an unfinished one ("resume") or leave it to the live process
that owns it ("wait"). Claims are atomic across processes and hosts: inserts rely on the
unique ``config_hash`` and status changes are compare-and-swap updates
(``UPDATE ... WHERE id = ? AND status = ?`` checked by rowcount).

Owner liveness: on this host, the owner is alive while its pid exists and started at the
recorded time (guards against pid reuse, Linux only); on another host, while its
heartbeat is younger than ``stale_after_s``. Claims, heartbeats and finishes are stamped
with the database server's clock, and heartbeat ages are measured against it
(:mod:`lunarexp.db.server_clock`): the hosts' own clocks do not matter.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import socket
import threading
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, Literal

from sqlalchemy import Connection, Engine, insert, select, update
from sqlalchemy.exc import IntegrityError

from lunarexp.db.credentials import without_url_password
from lunarexp.db.engine import begin_write, with_retry
from lunarexp.db.models import Run
from lunarexp.db.provenance import code_version, code_version_label, machine, package_versions
from lunarexp.db.server_clock import read_server_now, server_now
from lunarexp.db.writes import delete_run_results

log = logging.getLogger(__name__)

Action = Literal["cached", "new", "resume", "wait"]
DEFAULT_STALE_AFTER_S = 120.0
_runs = Run.__table__


class LostClaimError(RuntimeError):
    """This process no longer owns the run it tried to update."""


@dataclass(frozen=True)
class RunRecord:
    """A detached snapshot of one ``runs`` row (see :class:`lunarexp.db.models.Run`)."""

    id: int
    config_hash: str
    contact: str
    seed: int
    status: str
    config: dict[str, Any]
    code_version: str | None
    code_commit: str | None
    code_dirty: bool | None
    package_versions: dict[str, Any] | None
    machine: dict[str, Any] | None
    host: str | None
    pid: int | None
    pid_start_ticks: int | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None
    error: str | None
    parent_run_id: int | None
    artifact_dir: str | None
    last_checkpoint_iteration: int | None
    study_name: str | None
    trial_number: int | None


_FIELDS = tuple(f.name for f in dataclasses.fields(RunRecord))


@dataclass(frozen=True)
class Resolution:
    """The outcome of :meth:`RunRegistry.resolve`; ``reason`` says why, for logs."""

    action: Action
    run: RunRecord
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


class RunRegistry:
    """Runs in the ``runs`` table, seen from one process (``host``, ``pid``)."""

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
    def resolve(
        self,
        config_hash: str,
        config: dict[str, Any],
        contact: str,
        seed: int,
        force: bool,
        artifact_root: Path,
        parent_run_id: int | None = None,
        study_name: str | None = None,
        trial_number: int | None = None,
        train_physics_hz: float | None = None,
    ) -> Resolution:
        """Decide what this process does with ``config_hash``; claim the run if it is ours.

        - completed, not ``force``: "cached", nothing changes;
        - completed, ``force``: its results are deleted and it is claimed: "new";
        - running with a live owner: "wait" (see :meth:`wait_for`);
        - running with a dead owner: marked failed, then as below;
        - failed / interrupted / pending: claimed: "resume";
        - absent: inserted as running: "new".
        A claim sets status running, this host/pid, started_at and heartbeat_at, and
        creates ``artifact_root / run_<id:05d>_<hash[:10]>``.
        """
        commit, dirty = code_version()
        claim = {
            "config": without_url_password(config),
            "contact": contact,
            "seed": seed,
            "parent_run_id": parent_run_id,
            "study_name": study_name,
            "trial_number": trial_number,
            "train_physics_hz": train_physics_hz,
            "code_commit": commit,
            "code_dirty": dirty,
            "code_version": code_version_label(commit, dirty),
            "package_versions": package_versions(),
            "machine": machine(),
        }
        for _ in range(20):
            try:
                resolution = with_retry(
                    lambda: self._resolve_once(config_hash, claim, force, Path(artifact_root))
                )
            except IntegrityError:
                # Another process inserted the same hash first; look again.
                continue
            if resolution is not None:
                if resolution.action in ("new", "resume"):
                    Path(resolution.run.artifact_dir).mkdir(parents=True, exist_ok=True)
                return resolution
        raise RuntimeError(f"could not resolve run {config_hash[:10]}: state kept changing")

    def _resolve_once(
        self, config_hash: str, claim: dict[str, Any], force: bool, artifact_root: Path
    ) -> Resolution | None:
        """One attempt in one transaction; None means "state changed, try again"."""
        with begin_write(self.engine) as conn:
            row = self._find(conn, config_hash)
            now = read_server_now(conn)
            if row is None:
                run_id = conn.execute(
                    insert(_runs)
                    .values(
                        **claim,
                        **self._owner(),
                        config_hash=config_hash,
                        status="running",
                        created_at=server_now(),
                    )
                    .returning(_runs.c.id)
                ).scalar_one()
                artifact_dir = artifact_root / f"run_{run_id:05d}_{config_hash[:10]}"
                conn.execute(
                    update(_runs).where(_runs.c.id == run_id).values(artifact_dir=str(artifact_dir))
                )
                return Resolution("new", self._get(conn, run_id), "no run with this config")

            if row.status == "completed":
                if not force:
                    return Resolution("cached", row, "completed before")
                fresh = {"error": None, "finished_at": None, "last_checkpoint_iteration": None}
                claimed = self._claim(
                    conn, row, {**claim, **fresh}, artifact_root, "new", "forced rerun"
                )
                if claimed is not None:
                    delete_run_results(conn, row.id)
                return claimed

            if row.status == "running":
                dead_reason = self._dead_reason(row, now, self.stale_after_s)
                if dead_reason is None:
                    return Resolution("wait", row, f"running in process {row.pid} on {row.host}")
                if not self._mark_failed(conn, row, dead_reason):
                    return None
                row = self._get(conn, row.id)
                return self._claim(conn, row, claim, artifact_root, "resume", dead_reason)

            return self._claim(conn, row, claim, artifact_root, "resume", f"was {row.status}")

    def _claim(
        self,
        conn: Connection,
        row: RunRecord,
        values: dict[str, Any],
        artifact_root: Path,
        action: Action,
        reason: str,
    ) -> Resolution | None:
        artifact_dir = row.artifact_dir or str(
            artifact_root / f"run_{row.id:05d}_{row.config_hash[:10]}"
        )
        result = conn.execute(
            update(_runs)
            .where(_runs.c.id == row.id, _runs.c.status == row.status)
            .values(**values, **self._owner(), status="running", artifact_dir=artifact_dir)
        )
        if result.rowcount != 1:
            return None
        return Resolution(action, self._get(conn, row.id), reason)

    def _owner(self) -> dict[str, Any]:
        return {
            "host": self.host,
            "pid": self.pid,
            "pid_start_ticks": self._pid_start_ticks,
            "started_at": server_now(),
            "heartbeat_at": server_now(),
        }

    def _dead_reason(self, row: RunRecord, now: datetime, stale_after_s: float) -> str | None:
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

    def _mark_failed(self, conn: Connection, row: RunRecord, error: str) -> bool:
        result = conn.execute(
            update(_runs)
            .where(
                _runs.c.id == row.id,
                _runs.c.status == "running",
                _runs.c.host == row.host,
                _runs.c.pid == row.pid,
            )
            .values(status="failed", error=error, finished_at=server_now())
        )
        if result.rowcount == 1:
            log.warning("run %d marked failed: %s", row.id, error)
        return result.rowcount == 1

    # ---------------------------------------------------------------- owner updates
    def heartbeat(self, run_id: int) -> bool:
        """Refresh heartbeat_at of a run this process owns; False if it lost the claim."""
        return self._update_owned(run_id, {"heartbeat_at": server_now()}, running_only=True)

    def set_checkpoint(self, run_id: int, iteration: int) -> None:
        """Record that the checkpoint of ``iteration`` is on disk (for resume)."""
        self._require(self._update_owned(run_id, {"last_checkpoint_iteration": iteration}), run_id)

    def complete(self, run_id: int) -> None:
        """Mark the run completed (it is then "cached" for later resolves)."""
        self._finish(run_id, "completed", None)

    def fail(self, run_id: int, error: str) -> None:
        """Mark the run failed with ``error`` (a later resolve resumes it)."""
        self._finish(run_id, "failed", error)

    def interrupt(self, run_id: int, reason: str | None = None) -> None:
        """Mark the run interrupted, e.g. on Ctrl-C, ``scancel`` or a SLURM time limit;
        ``reason`` (who stopped it, how far it got) is kept as its error."""
        self._finish(run_id, "interrupted", reason)

    def _finish(self, run_id: int, status: str, error: str | None) -> None:
        values = {
            "status": status,
            "error": error,
            "finished_at": server_now(),
            "heartbeat_at": server_now(),
        }
        self._require(self._update_owned(run_id, values), run_id)

    def _update_owned(
        self, run_id: int, values: dict[str, Any], *, running_only: bool = False
    ) -> bool:
        """Update a row only while this process is its owner (it may have been marked
        failed for a stale heartbeat meanwhile; the owner finishing still wins, unless
        another process has claimed the run since)."""
        conditions = [_runs.c.id == run_id, _runs.c.host == self.host, _runs.c.pid == self.pid]
        if running_only:
            conditions.append(_runs.c.status == "running")

        def run() -> bool:
            with begin_write(self.engine) as conn:
                return conn.execute(update(_runs).where(*conditions).values(**values)).rowcount == 1

        return with_retry(run)

    def _require(self, updated: bool, run_id: int) -> None:
        if not updated:
            raise LostClaimError(
                f"run {run_id} is not owned by process {self.pid} on host {self.host} "
                "(absent, or claimed by another process)"
            )

    # ---------------------------------------------------------------- reads
    def get(self, run_id: int) -> RunRecord | None:
        """The run with ``run_id``, or None."""
        with self.engine.connect() as conn:
            return self._get(conn, run_id, required=False)

    def find(self, config_hash: str) -> RunRecord | None:
        """The run with ``config_hash``, or None."""
        with self.engine.connect() as conn:
            return self._find(conn, config_hash)

    def wait_for(
        self,
        run_id: int,
        poll_s: float = 2.0,
        stale_after_s: float | None = None,
        timeout_s: float | None = None,
    ) -> str:
        """Poll until the run leaves "running"; returns its final status.

        A dead owner (see the module docstring) gets the run marked failed, and "failed"
        is returned. Raises ``TimeoutError`` after ``timeout_s`` (None: wait forever).
        """
        stale_after_s = self.stale_after_s if stale_after_s is None else stale_after_s
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            row = self.get(run_id)
            if row is None:
                raise KeyError(f"no run with id {run_id}")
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
                raise TimeoutError(f"run {run_id} still running after {timeout_s} s")
            time.sleep(poll_s)

    def _mark_failed_tx(self, row: RunRecord, reason: str) -> bool:
        with begin_write(self.engine) as conn:
            return self._mark_failed(conn, row, reason)

    @staticmethod
    def _find(conn: Connection, config_hash: str) -> RunRecord | None:
        row = (
            conn.execute(select(_runs).where(_runs.c.config_hash == config_hash)).mappings().first()
        )
        return None if row is None else _record(row)

    @staticmethod
    def _get(conn: Connection, run_id: int, *, required: bool = True) -> RunRecord | None:
        row = conn.execute(select(_runs).where(_runs.c.id == run_id)).mappings().first()
        if row is None and required:
            raise KeyError(f"no run with id {run_id}")
        return None if row is None else _record(row)


def _record(row: Any) -> RunRecord:
    return RunRecord(**{name: row[name] for name in _FIELDS})


class Heartbeat:
    """Context manager: a daemon thread refreshes the run's heartbeat every ``period_s``.

    Errors in the thread are logged, not raised (a missed beat only ages the heartbeat).
    ``lost`` turns True when the registry reports that this process lost the claim.
    """

    def __init__(self, registry: RunRegistry, run_id: int, period_s: float = 10.0) -> None:
        self.registry = registry
        self.run_id = run_id
        self.period_s = period_s
        self.lost = False
        self._stop = threading.Event()
        self._thread = threading.Thread(
            target=self._loop, name=f"heartbeat-run-{run_id}", daemon=True
        )

    def __enter__(self) -> Heartbeat:
        self._thread.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._stop.set()
        self._thread.join(timeout=max(5.0, self.period_s))

    def _loop(self) -> None:
        while not self._stop.wait(self.period_s):
            try:
                if not self.registry.heartbeat(self.run_id):
                    self.lost = True
                    log.error("run %d: heartbeat found the claim lost", self.run_id)
            except Exception:
                log.exception("run %d: heartbeat failed", self.run_id)
