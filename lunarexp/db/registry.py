"""The run registry: which config has run, who is running it, and claiming it atomically.

A run is keyed by the sha256 of its resolved config. :meth:`RunRegistry.resolve` decides,
for a process about to train that config, whether to reuse a finished run ("cached"),
start one ("new"), take over an unfinished one ("resume") or leave it to the live process
that owns it ("wait"), by the claim protocol of :mod:`lunarexp.db.claims` (atomic claims,
owner liveness on the database server's clock).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, update

from lunarexp.db.claims import ClaimRecord, ClaimRegistry, Resolution
from lunarexp.db.credentials import without_url_password
from lunarexp.db.models import Run
from lunarexp.db.provenance import code_version, code_version_label, machine, package_versions
from lunarexp.db.writes import delete_run_results


@dataclass(frozen=True)
class RunRecord(ClaimRecord):
    """A detached snapshot of one ``runs`` row (see :class:`lunarexp.db.models.Run`)."""

    config_hash: str
    contact: str
    seed: int
    config: dict[str, Any]
    code_version: str | None
    code_commit: str | None
    code_dirty: bool | None
    package_versions: dict[str, Any] | None
    machine: dict[str, Any] | None
    parent_run_id: int | None
    artifact_dir: str | None
    last_checkpoint_iteration: int | None
    study_name: str | None
    trial_number: int | None


class RunRegistry(ClaimRegistry[RunRecord]):
    """Runs in the ``runs`` table, seen from one process (``host``, ``pid``)."""

    table = Run.__table__
    key = ("config_hash",)
    record = RunRecord
    noun = "run"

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
    ) -> Resolution[RunRecord]:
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
        resolution = self._resolve(
            (config_hash,),
            claim,
            force,
            f"run {config_hash[:10]}",
            artifact_root=Path(artifact_root),
        )
        if resolution.action in ("new", "resume"):
            Path(resolution.record.artifact_dir).mkdir(parents=True, exist_ok=True)
        return resolution

    def _inserted(
        self, conn: Connection, row_id: int, key: tuple[str], *, artifact_root: Path
    ) -> None:
        artifact_dir = _artifact_dir(artifact_root, row_id, key[0])
        conn.execute(
            update(self.table).where(self.table.c.id == row_id).values(artifact_dir=artifact_dir)
        )

    def _claim_values(self, row: RunRecord, rerun: bool, *, artifact_root: Path) -> dict[str, Any]:
        values = {
            "artifact_dir": row.artifact_dir
            or _artifact_dir(artifact_root, row.id, row.config_hash)
        }
        if rerun:  # a forced rerun starts over
            values.update(error=None, finished_at=None, last_checkpoint_iteration=None)
        return values

    def _claimed(self, conn: Connection, row_id: int, rerun: bool) -> None:
        if rerun:
            delete_run_results(conn, row_id)

    def set_checkpoint(self, run_id: int, iteration: int) -> None:
        """Record that the checkpoint of ``iteration`` is on disk (for resume)."""
        self._require(self._update_owned(run_id, {"last_checkpoint_iteration": iteration}), run_id)


def _artifact_dir(artifact_root: Path, run_id: int, config_hash: str) -> str:
    return str(artifact_root / f"run_{run_id:05d}_{config_hash[:10]}")
