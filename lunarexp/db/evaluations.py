"""The evaluation registry: which evaluation of which policy has run, who runs it, claims.

An evaluation (table ``evaluations``, :class:`lunarexp.db.models.Evaluation`) is keyed by
its policy's run and the hash of its evaluation config. :meth:`EvaluationRegistry.resolve`
decides, like :meth:`lunarexp.db.registry.RunRegistry.resolve` does for runs, whether a
process serves a completed one from the database ("cached"), starts one ("new"), takes
over an unfinished one ("resume") or waits for the live process that owns it ("wait"),
by the same claim protocol (:mod:`lunarexp.db.claims`). Every claim deletes the rollouts
an earlier, unfinished attempt left: only a ``completed`` evaluation has rollouts that are
all there. A failure reported through :meth:`EvaluationRegistry.fail` or
:meth:`~EvaluationRegistry.interrupt` deletes them at once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sqlalchemy import Connection, insert, or_, select, update

from lunarexp.db.claims import ClaimRecord, ClaimRegistry, Resolution
from lunarexp.db.credentials import without_url_password
from lunarexp.db.engine import begin_write, with_retry
from lunarexp.db.models import Evaluation, Rollout
from lunarexp.db.provenance import code_version, code_version_label
from lunarexp.db.server_clock import server_now
from lunarexp.db.writes import delete_evaluation_rollouts

_evaluations = Evaluation.__table__


@dataclass(frozen=True)
class EvaluationRecord(ClaimRecord):
    """A detached snapshot of one ``evaluations`` row (see :class:`Evaluation`)."""

    policy_run_id: int
    eval_config: dict[str, Any]
    eval_config_hash: str
    contact: str
    home: bool
    overrides: list[str] | None
    code_version: str | None
    code_commit: str | None
    code_dirty: bool | None


class EvaluationRegistry(ClaimRegistry[EvaluationRecord]):
    """Evaluations in the ``evaluations`` table, seen from one process (``host``, ``pid``)."""

    table = _evaluations
    key = ("policy_run_id", "eval_config_hash")
    record = EvaluationRecord
    noun = "evaluation"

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
    ) -> Resolution[EvaluationRecord]:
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
        return self._resolve(
            (int(policy_run_id), eval_config_hash),
            claim,
            force,
            f"evaluation {eval_config_hash[:10]} of run {policy_run_id}",
            created={"home": home},
        )

    def _claim_values(self, row: EvaluationRecord, rerun: bool) -> dict[str, Any]:
        return {"error": None, "finished_at": None}

    def _claimed(self, conn: Connection, row_id: int, rerun: bool) -> None:
        delete_evaluation_rollouts(conn, row_id)  # an earlier attempt's, or a forced rerun's

    def _finished(self, conn: Connection, row_id: int, status: str) -> None:
        if status != "completed":  # failed, interrupted: its rollouts are incomplete
            delete_evaluation_rollouts(conn, row_id)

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
