"""The evaluation registry: which evaluation of which policy has run, who runs it, claims.

An evaluation (table ``evaluations``, :class:`lunarexp.db.models.Evaluation`) is keyed by
its policy's run and the hash of its evaluation config. :meth:`EvaluationRegistry.resolve`
decides, like :meth:`lunarexp.db.registry.RunRegistry.resolve` does for runs, whether a
process serves a completed one from the database ("cached"), starts one ("new"), takes
over an unfinished one ("resume") or waits for the live process that owns it ("wait").
Claims are atomic the same way (unique key on insert, compare-and-swap status updates),
owner liveness is the run registry's rule (pid on this host, heartbeat on the database
server's clock elsewhere), and every claim deletes the rollouts an earlier, unfinished
attempt left: only a ``completed`` evaluation has rollouts that are all there. A failure
reported through :meth:`EvaluationRegistry.fail` or :meth:`~EvaluationRegistry.interrupt`
deletes them at once.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import socket
import time
from dataclasses import dataclass
from datetime import datetime
from typing import Any, Literal

from sqlalchemy import Connection, Engine, insert, or_, select, update
from sqlalchemy.exc import IntegrityError

from lunarexp.db.credentials import without_url_password
from lunarexp.db.engine import begin_write, with_retry
from lunarexp.db.models import Evaluation, Rollout
from lunarexp.db.provenance import code_version, code_version_label
from lunarexp.db.registry import DEFAULT_STALE_AFTER_S, RunRegistry
from lunarexp.db.server_clock import read_server_now, server_now
from lunarexp.db.writes import delete_evaluation_rollouts

log = logging.getLogger(__name__)

Action = Literal["cached", "new", "resume", "wait"]
_evaluations = Evaluation.__table__


class LostEvaluationError(RuntimeError):
    """This process no longer owns the evaluation it tried to update."""


@dataclass(frozen=True)
class EvaluationRecord:
    """A detached snapshot of one ``evaluations`` row (see :class:`Evaluation`)."""

    id: int
    policy_run_id: int
    eval_config: dict[str, Any]
    eval_config_hash: str
    contact: str
    home: bool
    overrides: list[str] | None
    status: str
    code_version: str | None
    code_commit: str | None
    code_dirty: bool | None
    host: str | None
    pid: int | None
    pid_start_ticks: int | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None
    error: str | None


_FIELDS = tuple(f.name for f in dataclasses.fields(EvaluationRecord))


@dataclass(frozen=True)
class EvaluationResolution:
    """The outcome of :meth:`EvaluationRegistry.resolve`; ``reason`` says why, for logs."""

    action: Action
    evaluation: EvaluationRecord
    reason: str = ""


class EvaluationRegistry:
    """Evaluations in the ``evaluations`` table, seen from one process (``host``, ``pid``)."""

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
        # One liveness rule for runs and evaluations: the run registry's.
        self._runs = RunRegistry(
            engine,
            stale_after_s=stale_after_s,
            host=host or socket.gethostname(),
            pid=pid or os.getpid(),
        )
        self.host, self.pid = self._runs.host, self._runs.pid

    # ---------------------------------------------------------------- resolve
    def resolve(
        self,
        policy_run_id: int,
        eval_config_hash: str,
        eval_config: dict[str, Any],
        contact: str,
        overrides: list[str],
        *,
        force: bool = False,
        home: bool = False,
    ) -> EvaluationResolution:
        """Decide what this process does with this evaluation; claim it if it is ours.

        - completed, not ``force``: "cached", nothing changes;
        - completed, ``force``: its rollouts are deleted and it is claimed: "new";
        - running with a live owner: "wait" (see :meth:`wait_for`);
        - running with a dead owner: marked failed, then as below;
        - failed / interrupted / pending: its rollouts are deleted, it is claimed: "resume";
        - absent: inserted as running: "new".
        ``home`` marks a run's post-training evaluation (see :class:`Evaluation`).
        """
        commit, dirty = code_version()
        claim = {
            "eval_config": without_url_password(eval_config),
            "contact": contact,
            "overrides": list(overrides),
            "code_commit": commit,
            "code_dirty": dirty,
            "code_version": code_version_label(commit, dirty),
        }
        key = (int(policy_run_id), eval_config_hash)
        for _ in range(20):
            try:
                resolution = with_retry(lambda: self._resolve_once(key, claim, force, home))
            except IntegrityError:
                continue  # another process inserted the same key first; look again
            if resolution is not None:
                return resolution
        raise RuntimeError(
            f"could not resolve evaluation {eval_config_hash[:10]} of run "
            f"{policy_run_id}: state kept changing"
        )

    def _resolve_once(
        self, key: tuple[int, str], claim: dict[str, Any], force: bool, home: bool
    ) -> EvaluationResolution | None:
        """One attempt in one transaction; None means "state changed, try again"."""
        with begin_write(self.engine) as conn:
            row = self._find(conn, *key)
            if row is None:
                evaluation_id = conn.execute(
                    insert(_evaluations)
                    .values(
                        **claim,
                        **self._owner(),
                        policy_run_id=key[0],
                        eval_config_hash=key[1],
                        home=home,
                        status="running",
                        created_at=server_now(),
                    )
                    .returning(_evaluations.c.id)
                ).scalar_one()
                return EvaluationResolution(
                    "new", self._get(conn, evaluation_id), "no evaluation with this config"
                )
            if row.status == "completed":
                if not force:
                    return EvaluationResolution("cached", row, "completed before")
                return self._claim(conn, row, claim, "new", "forced rerun")
            if row.status == "running":
                dead_reason = self._runs._dead_reason(
                    row, read_server_now(conn), self.stale_after_s
                )
                if dead_reason is None:
                    return EvaluationResolution(
                        "wait", row, f"running in process {row.pid} on {row.host}"
                    )
                if not self._mark_failed(conn, row, dead_reason):
                    return None
                return self._claim(conn, self._get(conn, row.id), claim, "resume", dead_reason)
            return self._claim(conn, row, claim, "resume", f"was {row.status}")

    def claim_home(
        self, run_id: int, eval_config_hash: str, eval_config: dict[str, Any], contact: str
    ) -> EvaluationRecord:
        """Claim the home evaluation of run ``run_id`` for this process, whatever its state
        (inserted if absent), its earlier rollouts deleted: the process that owns a run
        owns its home evaluation."""
        commit, dirty = code_version()
        values = {
            "eval_config": without_url_password(eval_config),
            "eval_config_hash": eval_config_hash,
            "contact": contact,
            "overrides": [],
            "home": True,
            "code_commit": commit,
            "code_dirty": dirty,
            "code_version": code_version_label(commit, dirty),
            **self._owner(),
            "status": "running",
            "error": None,
            "finished_at": None,
        }

        def run() -> EvaluationRecord:
            with begin_write(self.engine) as conn:
                row = conn.execute(
                    select(_evaluations.c.id).where(
                        _evaluations.c.policy_run_id == run_id, _evaluations.c.home
                    )
                ).first()
                row = row or self._find(conn, int(run_id), eval_config_hash)
                if row is None:
                    evaluation_id = conn.execute(
                        insert(_evaluations)
                        .values(**values, policy_run_id=run_id, created_at=server_now())
                        .returning(_evaluations.c.id)
                    ).scalar_one()
                else:
                    evaluation_id = row.id
                    conn.execute(
                        update(_evaluations).where(_evaluations.c.id == row.id).values(**values)
                    )
                    delete_evaluation_rollouts(conn, evaluation_id)
                return self._get(conn, evaluation_id)

        return with_retry(run)

    def _claim(
        self,
        conn: Connection,
        row: EvaluationRecord,
        values: dict[str, Any],
        action: Action,
        reason: str,
    ) -> EvaluationResolution | None:
        result = conn.execute(
            update(_evaluations)
            .where(_evaluations.c.id == row.id, _evaluations.c.status == row.status)
            .values(**values, **self._owner(), status="running", error=None, finished_at=None)
        )
        if result.rowcount != 1:
            return None
        delete_evaluation_rollouts(conn, row.id)
        return EvaluationResolution(action, self._get(conn, row.id), reason)

    def _owner(self) -> dict[str, Any]:
        return {
            "host": self.host,
            "pid": self.pid,
            "pid_start_ticks": self._runs._pid_start_ticks,
            "started_at": server_now(),
            "heartbeat_at": server_now(),
        }

    def _mark_failed(self, conn: Connection, row: EvaluationRecord, error: str) -> bool:
        result = conn.execute(
            update(_evaluations)
            .where(
                _evaluations.c.id == row.id,
                _evaluations.c.status == "running",
                _evaluations.c.host == row.host,
                _evaluations.c.pid == row.pid,
            )
            .values(status="failed", error=error, finished_at=server_now())
        )
        if result.rowcount == 1:
            log.warning("evaluation %d marked failed: %s", row.id, error)
        return result.rowcount == 1

    # ---------------------------------------------------------------- owner updates
    def heartbeat(self, evaluation_id: int) -> bool:
        """Refresh heartbeat_at of an evaluation this process owns; False if it lost it."""
        return self._update_owned(evaluation_id, {"heartbeat_at": server_now()}, running_only=True)

    def complete(self, evaluation_id: int) -> None:
        """Mark the evaluation completed (it is then "cached" for later resolves)."""
        self._finish(evaluation_id, "completed", None)

    def fail(self, evaluation_id: int, error: str) -> None:
        """Mark the evaluation failed with ``error`` and delete its rollouts."""
        self._finish(evaluation_id, "failed", error)

    def interrupt(self, evaluation_id: int, reason: str | None = None) -> None:
        """Mark the evaluation interrupted (Ctrl-C, SIGTERM) and delete its rollouts."""
        self._finish(evaluation_id, "interrupted", reason)

    def _finish(self, evaluation_id: int, status: str, error: str | None) -> None:
        values = {
            "status": status,
            "error": error,
            "finished_at": server_now(),
            "heartbeat_at": server_now(),
        }
        updated = self._update_owned(evaluation_id, values, drop_rollouts=status != "completed")
        if not updated:
            raise LostEvaluationError(
                f"evaluation {evaluation_id} is not owned by process {self.pid} on host "
                f"{self.host} (absent, or claimed by another process)"
            )

    def _update_owned(
        self,
        evaluation_id: int,
        values: dict[str, Any],
        *,
        running_only: bool = False,
        drop_rollouts: bool = False,
    ) -> bool:
        conditions = [
            _evaluations.c.id == evaluation_id,
            _evaluations.c.host == self.host,
            _evaluations.c.pid == self.pid,
        ]
        if running_only:
            conditions.append(_evaluations.c.status == "running")

        def run() -> bool:
            with begin_write(self.engine) as conn:
                updated = (
                    conn.execute(update(_evaluations).where(*conditions).values(**values)).rowcount
                    == 1
                )
                if updated and drop_rollouts:
                    delete_evaluation_rollouts(conn, evaluation_id)
                return updated

        return with_retry(run)

    # ---------------------------------------------------------------- reads
    def get(self, evaluation_id: int) -> EvaluationRecord | None:
        """The evaluation with ``evaluation_id``, or None."""
        with self.engine.connect() as conn:
            return self._get(conn, evaluation_id, required=False)

    def find(self, policy_run_id: int, eval_config_hash: str) -> EvaluationRecord | None:
        """The evaluation of run ``policy_run_id``'s policy with this config hash, or None."""
        with self.engine.connect() as conn:
            return self._find(conn, int(policy_run_id), eval_config_hash)

    def wait_for(
        self, evaluation_id: int, poll_s: float = 2.0, timeout_s: float | None = None
    ) -> str:
        """Poll until the evaluation leaves "running"; returns its final status. A dead
        owner gets it marked failed ("failed" is returned). ``TimeoutError`` after
        ``timeout_s`` (None: wait forever)."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            row = self.get(evaluation_id)
            if row is None:
                raise KeyError(f"no evaluation with id {evaluation_id}")
            if row.status != "running":
                return row.status
            with self.engine.connect() as conn:
                now = read_server_now(conn)
            reason = self._runs._dead_reason(row, now, self.stale_after_s)
            if reason is not None:
                # with_retry calls the lambda now, inside this iteration: no late binding
                with_retry(lambda: self._mark_failed_tx(row, reason))  # noqa: B023
                continue
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"evaluation {evaluation_id} still running after {timeout_s} s")
            time.sleep(poll_s)

    def _mark_failed_tx(self, row: EvaluationRecord, reason: str) -> bool:
        with begin_write(self.engine) as conn:
            return self._mark_failed(conn, row, reason)

    @staticmethod
    def _find(
        conn: Connection, policy_run_id: int, eval_config_hash: str
    ) -> EvaluationRecord | None:
        row = (
            conn.execute(
                select(_evaluations).where(
                    _evaluations.c.policy_run_id == policy_run_id,
                    _evaluations.c.eval_config_hash == eval_config_hash,
                )
            )
            .mappings()
            .first()
        )
        return None if row is None else _record(row)

    @staticmethod
    def _get(
        conn: Connection, evaluation_id: int, *, required: bool = True
    ) -> EvaluationRecord | None:
        row = (
            conn.execute(select(_evaluations).where(_evaluations.c.id == evaluation_id))
            .mappings()
            .first()
        )
        if row is None and required:
            raise KeyError(f"no evaluation with id {evaluation_id}")
        return None if row is None else _record(row)


def _record(row: Any) -> EvaluationRecord:
    return EvaluationRecord(**{name: row[name] for name in _FIELDS})


def home_rollout():
    """SQLAlchemy condition on :class:`~lunarexp.db.models.Rollout`: as
    :func:`home_evaluation_sql`."""
    return or_(
        Rollout.evaluation_id.is_(None),
        Rollout.evaluation_id.in_(select(_evaluations.c.id).where(_evaluations.c.home)),
    )


def home_evaluation_sql(rollout_alias: str = "ro") -> str:
    """SQL condition on a ``rollouts`` alias: the rollout belongs to its run's home
    evaluation (or to no evaluation: written outside one, which counts as home)."""
    return (
        f"({rollout_alias}.evaluation_id IS NULL OR {rollout_alias}.evaluation_id IN "
        "(SELECT he.id FROM evaluations he WHERE he.home))"
    )
