"""The invariants a lunarexp database keeps whatever fault hit the processes writing it.

:func:`audit` reads a database and returns an :class:`Audit`: what it found (runs by
status, rows expected and present) and every broken invariant as one line in
``problems``:

- every run is either ``completed`` with exactly its expected rows, or visibly not
  completed (``failed``, ``interrupted``, ``pending``, or ``running`` with a live owner);
  a completed run has train iterations ``start + 1 .. total`` of its schedule, each with
  the same reward terms, its final checkpoint on disk and readable, and a completed home
  evaluation;
- a completed evaluation has, for each scenario of its config, traversals ``0 .. n - 1``
  (``scale.eval_traversals``), each with 12 joint samples and (``eval.store_foot_samples``)
  4 foot samples per recorded step, steps ``0 .. T - 1``, ``T`` the scenario's step count
  unless the traversal fell or diverged, and one ``rollout_moments`` row when ``T > 0``;
- no duplicate run (config hash; study trial and contact), evaluation (policy run and
  config hash; home per run), rollout (evaluation, scenario, index) or Optuna trial;
- nothing ``running`` without a live owner (pid on this host, heartbeat elsewhere: the
  registry's rule). Right after a SIGKILL such rows are what the kill left, and the next
  claim takes them over: ``after_kill=True`` counts them as ``orphaned`` instead;
- SQLite: ``PRAGMA integrity_check`` and ``PRAGMA foreign_key_check`` clean.

The expected counts come from each row's own stored config, the way the pipeline derives
them (:func:`lunarexp.train.curriculum.schedule_from_config`,
:func:`lunarexp.evaluate.driver.scenario_steps`), not from the test that made the run.
"""

from __future__ import annotations

import socket
from collections import Counter
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from sqlalchemy import Engine, create_engine, inspect, text

JOINTS_PER_STEP = 12
FEET_PER_STEP = 4


@dataclass
class Audit:
    """What :func:`audit` found; ``ok`` when ``problems`` is empty."""

    runs_by_status: Counter = field(default_factory=Counter)
    evaluations_by_status: Counter = field(default_factory=Counter)
    orphaned: list[str] = field(default_factory=list)
    """``running`` rows whose owner is gone (allowed with ``after_kill``)."""
    rows_expected: int = 0
    """Rows (iterations, rollouts, samples, moments) the completed runs and evaluations
    should hold."""
    rows_found: int = 0
    rows_lost: int = 0
    """Expected rows that are missing."""
    duplicates: int = 0
    """Rows beyond the one a key allows, and rows no completed record expects."""
    integrity: str = "ok"
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def runs_completed(self) -> int:
        return self.runs_by_status["completed"]

    def summary(self) -> str:
        runs = ", ".join(f"{n} {s}" for s, n in sorted(self.runs_by_status.items()))
        return (
            f"runs: {runs or 'none'}; rows {self.rows_found}/{self.rows_expected} "
            f"(lost {self.rows_lost}, duplicates {self.duplicates}); integrity {self.integrity}"
            + (f"; orphaned: {len(self.orphaned)}" if self.orphaned else "")
        )


def audit(url_or_engine: str | Engine, *, after_kill: bool = False) -> Audit:
    """Check every invariant (module docstring) of the database at ``url_or_engine``."""
    engine = create_engine(url_or_engine) if isinstance(url_or_engine, str) else url_or_engine
    result = Audit()
    try:
        with engine.connect() as conn:
            _integrity(conn, result)
            _duplicates(conn, result)
            _owners(conn, result, after_kill)
            _completed_runs(conn, result)
            _completed_evaluations(conn, result)
    finally:
        if isinstance(url_or_engine, str):
            engine.dispose()
    return result


def _rows(conn, sql: str, **params) -> list:
    return conn.execute(text(sql), params).fetchall()


def _integrity(conn, result: Audit) -> None:
    if conn.dialect.name != "sqlite":
        result.integrity = "n/a"
        return
    checked = [r[0] for r in _rows(conn, "PRAGMA integrity_check")]
    if checked != ["ok"]:
        result.integrity = "; ".join(checked[:3])
        result.problems.append(f"integrity_check: {result.integrity}")
    broken = _rows(conn, "PRAGMA foreign_key_check")
    if broken:
        result.integrity = f"{len(broken)} broken references"
        result.problems.append(f"foreign_key_check: {broken[:3]}")


_DUPLICATE_KEYS = {
    "runs by config hash": "SELECT config_hash, count(*) FROM runs GROUP BY config_hash",
    "runs by study trial": (
        "SELECT study_name, trial_number, contact, count(*) FROM runs "
        "WHERE study_name IS NOT NULL GROUP BY study_name, trial_number, contact"
    ),
    "evaluations by policy and config": (
        "SELECT policy_run_id, eval_config_hash, count(*) FROM evaluations "
        "GROUP BY policy_run_id, eval_config_hash"
    ),
    "home evaluations by run": (
        "SELECT policy_run_id, count(*) FROM evaluations WHERE home GROUP BY policy_run_id"
    ),
    "rollouts by evaluation, scenario and index": (
        'SELECT evaluation_id, run_id, scenario, "index", count(*) FROM rollouts '
        'GROUP BY evaluation_id, CASE WHEN evaluation_id IS NULL THEN run_id END, scenario, "index"'
    ),
}


def _duplicates(conn, result: Audit) -> None:
    queries = dict(_DUPLICATE_KEYS)
    if "trials" in inspect(conn).get_table_names():  # Optuna's, in the same database
        queries["optuna trials by study and number"] = (
            "SELECT study_id, number, count(*) FROM trials GROUP BY study_id, number"
        )
    for what, sql in queries.items():
        extra = [row for row in _rows(conn, sql) if row[-1] > 1]
        if extra:
            result.duplicates += sum(row[-1] - 1 for row in extra)
            result.problems.append(f"duplicate {what}: {[tuple(r) for r in extra[:3]]}")


def _owners(conn, result: Audit, after_kill: bool) -> None:
    from lunarexp.db.claims import DEFAULT_STALE_AFTER_S, pid_alive

    host = socket.gethostname()
    now = datetime.now(UTC)
    for table in ("runs", "evaluations"):
        rows = _rows(
            conn,
            f"SELECT id, status, host, pid, pid_start_ticks, heartbeat_at FROM {table}",
        )
        counter = result.runs_by_status if table == "runs" else result.evaluations_by_status
        for row_id, status, row_host, pid, ticks, heartbeat in rows:
            counter[status] += 1
            if status != "running":
                continue
            if row_host == host and pid is not None:
                alive = pid_alive(int(pid), ticks)
            else:
                beat = _utc(heartbeat)
                alive = beat is not None and (now - beat).total_seconds() <= DEFAULT_STALE_AFTER_S
            if alive:
                continue
            what = f"{table[:-1]} {row_id} running in dead process {pid} on {row_host}"
            if after_kill:
                result.orphaned.append(what)
            else:
                result.problems.append(f"{what} (nothing took it over)")


def _utc(value) -> datetime | None:
    if value is None:
        return None
    if isinstance(value, str):
        value = datetime.fromisoformat(value)
    return value if value.tzinfo else value.replace(tzinfo=UTC)


def _completed_runs(conn, result: Audit) -> None:
    from lunarexp.stored_run import run_config
    from lunarexp.train.checkpoints import CheckpointError, checkpoint_path, read_checkpoint
    from lunarexp.train.curriculum import schedule_from_config

    runs = _rows(
        conn,
        "SELECT id, config, artifact_dir, last_checkpoint_iteration FROM runs "
        "WHERE status = 'completed'",
    )
    for run_id, config, artifact_dir, last_checkpoint in runs:
        schedule = schedule_from_config(run_config(_json(config)))
        expected = set(range(schedule.start_iteration + 1, schedule.total_iterations + 1))
        found = [r[0] for r in _rows(conn, _ITERATIONS, run=run_id)]
        _count(result, f"run {run_id} train_iterations", expected, Counter(found))
        terms = Counter(r[0] for r in _rows(conn, _TERM_COUNTS, run=run_id))
        if len(terms) > 1:
            result.problems.append(f"run {run_id}: iterations with unequal reward terms {terms}")
        homes = _rows(
            conn, "SELECT status FROM evaluations WHERE policy_run_id = :run AND home", run=run_id
        )
        if [h[0] for h in homes] != ["completed"]:
            result.problems.append(f"run {run_id} completed with home evaluation(s) {homes}")
        if last_checkpoint != schedule.total_iterations:
            result.problems.append(
                f"run {run_id} completed with last_checkpoint_iteration {last_checkpoint}, "
                f"not {schedule.total_iterations}"
            )
        path = checkpoint_path(artifact_dir, schedule.total_iterations)
        try:
            read_checkpoint(path)
        except (CheckpointError, OSError) as exc:
            result.problems.append(f"run {run_id} completed but its final policy: {exc}")


_ITERATIONS = "SELECT iteration FROM train_iterations WHERE run_id = :run"
_TERM_COUNTS = (
    "SELECT count(t.term) FROM train_iterations i LEFT JOIN train_reward_terms t "
    "ON t.run_id = i.run_id AND t.iteration = i.iteration WHERE i.run_id = :run "
    "GROUP BY i.iteration"
)


def _completed_evaluations(conn, result: Audit) -> None:
    from lunarexp.evaluate.driver import scenario_steps
    from lunarexp.stored_run import run_config

    joints = _per_rollout(conn, "joint_samples")
    feet = _per_rollout(conn, "foot_samples")
    moments = Counter(r[0] for r in _rows(conn, "SELECT rollout_id FROM rollout_moments"))
    evaluations = _rows(conn, "SELECT id, eval_config FROM evaluations WHERE status = 'completed'")
    for evaluation_id, config in evaluations:
        cfg = run_config(_json(config))
        n = int(cfg.scale.eval_traversals)
        rollouts = _rows(
            conn,
            'SELECT id, scenario, "index", duration_s, dt_s, fell, diverged FROM rollouts '
            "WHERE evaluation_id = :e",
            e=evaluation_id,
        )
        what = f"evaluation {evaluation_id}"
        expected_keys = {(str(sc.name), i) for sc in cfg.eval.scenarios for i in range(n)}
        _count(result, f"{what} rollouts", expected_keys, Counter((r[1], r[2]) for r in rollouts))
        steps_of = {str(sc.name): scenario_steps(cfg, sc) for sc in cfg.eval.scenarios}
        for rollout_id, scenario, index, duration_s, dt_s, fell, diverged in rollouts:
            if scenario not in steps_of:
                continue
            where = f"{what} rollout {rollout_id} ({scenario} #{index})"
            steps = round(duration_s / dt_s)
            if steps > steps_of[scenario] or (
                steps < steps_of[scenario] and not (fell or diverged)
            ):
                result.problems.append(
                    f"{where}: {steps} steps of {steps_of[scenario]}, neither fell nor diverged"
                )
            _samples(result, where, "joint", joints.get(rollout_id), steps, JOINTS_PER_STEP)
            per_step = FEET_PER_STEP if cfg.eval.store_foot_samples else 0
            _samples(result, where, "foot", feet.get(rollout_id), steps, per_step)
            expected_moments = 1 if steps > 0 else 0
            found = moments.get(rollout_id, 0)
            result.rows_expected += expected_moments
            result.rows_found += found
            _tally(result, f"{where} rollout_moments", expected_moments, found)


def _per_rollout(conn, table: str) -> dict[int, tuple[int, int, int, int]]:
    """rollout id -> (rows, distinct steps, first step, last step) of a sample table."""
    rows = _rows(
        conn,
        f"SELECT rollout_id, count(*), count(DISTINCT step), min(step), max(step) "
        f"FROM {table} GROUP BY rollout_id",
    )
    return {r[0]: tuple(r[1:]) for r in rows}


def _samples(result: Audit, where: str, kind: str, found, steps: int, per_step: int) -> None:
    rows, distinct, first, last = found or (0, 0, None, None)
    expected = steps * per_step
    result.rows_expected += expected
    result.rows_found += rows
    _tally(result, f"{where} {kind} samples", expected, rows)
    whole = (distinct, first, last) == (steps, 0, steps - 1)
    if per_step and steps and rows == expected and not whole:
        result.problems.append(f"{where}: {kind} samples at steps {first}..{last} ({distinct})")


def _count(result: Audit, what: str, expected: set, found: Counter) -> None:
    """Compare the keys a record should have with those it has (with multiplicity)."""
    result.rows_expected += len(expected)
    result.rows_found += sum(found.values())
    missing = expected - set(found)
    unexpected = {k: c for k, c in found.items() if k not in expected}
    repeated = {k: c - 1 for k, c in found.items() if k in expected and c > 1}
    if missing:
        result.rows_lost += len(missing)
        result.problems.append(f"{what}: missing {sorted(missing)[:5]} ({len(missing)})")
    if unexpected or repeated:
        result.duplicates += sum(unexpected.values()) + sum(repeated.values())
        result.problems.append(
            f"{what}: unexpected {sorted(unexpected)[:5]}, repeated {sorted(repeated)[:5]}"
        )


def _tally(result: Audit, what: str, expected: int, found: int) -> None:
    if found < expected:
        result.rows_lost += expected - found
        result.problems.append(f"{what}: {found} of {expected}")
    elif found > expected:
        result.duplicates += found - expected
        result.problems.append(f"{what}: {found}, expected {expected}")


def _json(value):
    import json

    return json.loads(value) if isinstance(value, str) else value


def sqlite_url(folder: str | Path) -> str:
    """The URL of the chaos cases' database in ``folder``."""
    return f"sqlite:///{Path(folder) / 'runs.db'}"
