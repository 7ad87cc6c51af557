"""Writes of training and evaluation results, each in one short transaction.

Sample arrays are column arrays: ``{"step": int[n], "joint": str[n], ...}``, one entry
per column of ``joint_samples`` / ``foot_samples`` (minus ``rollout_id``), all of length
n. NaN in a float column is stored as NULL on both backends (SQLite would do so anyway;
PostgreSQL would keep NaN), so SQL aggregates skip it the same way everywhere. A rollout's
``rollout_moments`` row is computed from its arrays and written with them.
Bulk rows go straight to the driver: ``executemany`` on SQLite, ``COPY`` on PostgreSQL.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from sqlalchemy import Connection, Engine, delete, insert, select

from lunarexp.db.engine import begin_write, with_retry
from lunarexp.db.models import (
    Evaluation,
    FootSample,
    JointSample,
    Rollout,
    RolloutMoments,
    TrainIteration,
    TrainRewardTerm,
)
from lunarexp.db.moments import sample_moments

# (column, kind, nullable) in insert order; kind is one of int, str, bool, float.
JOINT_SAMPLE_COLUMNS: tuple[tuple[str, str, bool], ...] = (
    ("step", "int", False),
    ("joint", "str", False),
    ("joint_kind", "str", False),
    ("torque_nm", "float", True),
    ("qdot_rad_s", "float", True),
    ("power_mech_w", "float", True),
    ("power_loss_w", "float", True),
    ("torque_abs_mean_nm", "float", True),
    ("torque_abs_max_nm", "float", True),
    ("torque_sq_mean_nm2", "float", True),
    ("power_net_w", "float", True),
)
FOOT_SAMPLE_COLUMNS: tuple[tuple[str, str, bool], ...] = (
    ("step", "int", False),
    ("foot", "str", False),
    ("contact", "bool", True),
    ("normal_force_n", "float", True),
    ("sinkage_m", "float", True),
    ("slip_speed_m_s", "float", True),
    ("foot_x_m", "float", True),
    ("foot_y_m", "float", True),
    ("foot_z_m", "float", True),
    ("bottomed", "bool", True),
)

ROWS_PER_STATEMENT = 128
"""Rows per multi-row INSERT on SQLite (x at most 12 parameters, far below SQLite's 32766)."""

_PG_TYPES = {"int": "int4", "str": "varchar", "bool": "bool", "float": "float8"}

_iterations = TrainIteration.__table__
_terms = TrainRewardTerm.__table__
_rollouts = Rollout.__table__
_moments = RolloutMoments.__table__
_evaluations = Evaluation.__table__


def write_iteration(
    engine: Engine,
    run_id: int,
    iteration: int,
    *,
    mean_reward: float | None,
    mean_episode_length: float | None,
    steps_per_s: float | None,
    iteration_time_s: float | None,
    reward_curriculum: float | None,
    terrain_difficulty: float | None,
    terms: Mapping[str, float],
    extra: Mapping[str, Any] | None = None,
) -> None:
    """Insert or replace the row of ``(run_id, iteration)`` and all its reward terms."""
    row = {
        "run_id": run_id,
        "iteration": iteration,
        "mean_reward": mean_reward,
        "mean_episode_length": mean_episode_length,
        "steps_per_s": steps_per_s,
        "iteration_time_s": iteration_time_s,
        "reward_curriculum": reward_curriculum,
        "terrain_difficulty": terrain_difficulty,
        "extra": dict(extra) if extra else None,
    }
    term_rows = [
        {"run_id": run_id, "iteration": iteration, "term": name, "value": _float_or_none(v)}
        for name, v in terms.items()
    ]

    def run() -> None:
        with begin_write(engine) as conn:
            _delete_iterations(conn, run_id, iteration, only=True)
            conn.execute(insert(_iterations), [row])
            if term_rows:
                conn.execute(insert(_terms), term_rows)

    with_retry(run)


def delete_iterations_after(engine: Engine, run_id: int, iteration: int) -> None:
    """Delete the iterations (and terms) of ``run_id`` numbered above ``iteration``.

    For a resume from the checkpoint of ``iteration``: the iterations trained again
    after it replace the rows of the interrupted attempt.
    """

    def run() -> None:
        with begin_write(engine) as conn:
            _delete_iterations(conn, run_id, iteration, only=False)

    with_retry(run)


def _delete_iterations(conn: Connection, run_id: int, iteration: int, *, only: bool) -> None:
    for table in (_terms, _iterations):
        match = table.c.iteration == iteration if only else table.c.iteration > iteration
        conn.execute(delete(table).where(table.c.run_id == run_id, match))


def delete_run_results(conn: Connection, run_id: int) -> None:
    """Delete every result row of ``run_id`` (iterations, terms, rollouts, samples,
    moments, and the evaluations of its policy, home and others).

    Runs inside the caller's transaction; explicit deletes rather than ON DELETE CASCADE
    so the outcome does not depend on SQLite's foreign_keys pragma.
    """
    delete_rollouts(conn, run_id)
    conn.execute(delete(_evaluations).where(_evaluations.c.policy_run_id == run_id))
    conn.execute(delete(_terms).where(_terms.c.run_id == run_id))
    conn.execute(delete(_iterations).where(_iterations.c.run_id == run_id))


def delete_rollouts(conn: Connection, run_id: int) -> None:
    """Delete the rollouts of ``run_id``, their samples and moments, in the caller's
    transaction."""
    rollout_ids = select(_rollouts.c.id).where(_rollouts.c.run_id == run_id).scalar_subquery()
    for table in (JointSample.__table__, FootSample.__table__, _moments):
        conn.execute(delete(table).where(table.c.rollout_id.in_(rollout_ids)))
    conn.execute(delete(_rollouts).where(_rollouts.c.run_id == run_id))


def delete_evaluation_rollouts(conn: Connection, evaluation_id: int) -> None:
    """Delete the rollouts written by one evaluation, their samples and moments, in the
    caller's transaction."""
    rollout_ids = (
        select(_rollouts.c.id).where(_rollouts.c.evaluation_id == evaluation_id).scalar_subquery()
    )
    for table in (JointSample.__table__, FootSample.__table__, _moments):
        conn.execute(delete(table).where(table.c.rollout_id.in_(rollout_ids)))
    conn.execute(delete(_rollouts).where(_rollouts.c.evaluation_id == evaluation_id))


def store_rollout(
    engine: Engine,
    rollout: Mapping[str, Any],
    joint_samples: Mapping[str, np.ndarray],
    foot_samples: Mapping[str, np.ndarray] | None = None,
) -> int:
    """Insert one rollout row, all its samples and (when it has joint samples) its
    ``rollout_moments`` row in ONE transaction; returns its id.

    ``rollout`` maps ``rollouts`` columns to values (``run_id``, ``scenario``, ``index``
    — or ``traversal_index`` —, the ``evaluation_id`` that wrote it, and the metrics).
    A process killed mid-call leaves no trace: the transaction never commits. Raises
    ``ValueError`` for a missing column or arrays of unequal length before touching the
    database.
    """
    return store_rollouts(engine, [(rollout, joint_samples, foot_samples)])[0]


def store_rollouts(
    engine: Engine,
    rollouts: Sequence[
        tuple[Mapping[str, Any], Mapping[str, np.ndarray], Mapping[str, np.ndarray] | None]
    ],
) -> list[int]:
    """:func:`store_rollout` for several ``(rollout, joint_samples, foot_samples)`` at once,
    all in ONE transaction; returns their ids in order.

    The rollout rows go in one multi-row INSERT (so they must name the same columns) and
    the moments rows in another; each rollout's samples go in through :func:`bulk_insert`.
    Every argument is checked before the database is touched. The transaction holds the
    write lock for all of them (on SQLite, every other writer waits): callers keep a batch
    to what a fraction of a second writes (evaluation:
    ``lunarexp.evaluate.traversals.STORE_ROWS_PER_TRANSACTION``).
    """
    values, joint_rows, foot_rows, moments = [], [], [], []
    for rollout, joint_samples, foot_samples in rollouts:
        row = dict(rollout)
        if "traversal_index" in row:
            row["index"] = row.pop("traversal_index")
        values.append(row)
        joint_rows.append(sample_matrix(joint_samples, JOINT_SAMPLE_COLUMNS, "joint_samples"))
        foot_rows.append(
            sample_matrix(foot_samples, FOOT_SAMPLE_COLUMNS, "foot_samples")
            if foot_samples is not None
            else None
        )
        moments.append(sample_moments(joint_samples))
    if not values:
        return []
    columns = set(values[0])
    if any(set(row) != columns for row in values[1:]):
        raise ValueError("rollouts: the rows of one call must name the same columns")

    def run() -> list[int]:
        with begin_write(engine) as conn:
            ids = list(
                conn.execute(
                    insert(_rollouts).returning(_rollouts.c.id, sort_by_parameter_order=True),
                    values,
                ).scalars()
            )
            for rollout_id, joints, feet in zip(ids, joint_rows, foot_rows, strict=True):
                bulk_insert(conn, "joint_samples", rollout_id, JOINT_SAMPLE_COLUMNS, joints)
                if feet is not None:
                    bulk_insert(conn, "foot_samples", rollout_id, FOOT_SAMPLE_COLUMNS, feet)
            moment_rows = [
                {"rollout_id": rollout_id, **m}
                for rollout_id, m in zip(ids, moments, strict=True)
                if m is not None
            ]
            if moment_rows:
                conn.execute(insert(_moments), moment_rows)
            return ids

    return with_retry(run)


def bulk_insert(
    conn: Connection,
    table: str,
    rollout_id: int,
    spec: tuple[tuple[str, str, bool], ...],
    matrix: np.ndarray,
) -> None:
    """Insert sample rows ``(rollout_id, *matrix[i])`` through the driver, inside
    ``conn``'s transaction: ``COPY ... FROM STDIN`` on PostgreSQL, multi-row INSERTs of
    :data:`ROWS_PER_STATEMENT` rows through ``executemany`` elsewhere.

    ``matrix`` is an object array (n, len(spec)) of Python values (see
    :func:`sample_matrix`).
    """
    n = matrix.shape[0]
    if n == 0:
        return
    names = ", ".join(["rollout_id", *(name for name, _, _ in spec)])
    if conn.dialect.name == "postgresql":
        cursor = conn.connection.driver_connection.cursor()
        try:
            # Binary COPY: ~5x faster to encode than text in psycopg's write_row.
            with cursor.copy(f"COPY {table} ({names}) FROM STDIN (FORMAT BINARY)") as copy:
                copy.set_types(["int4", *(_PG_TYPES[kind] for _, kind, _ in spec)])
                for row in matrix.tolist():
                    copy.write_row([rollout_id, *row])
        finally:
            cursor.close()
        return
    # One statement per row costs ~2x more than the row itself in sqlite3's executemany;
    # rollout_id is an int from the database, so it is inlined rather than bound.
    marker = "?" if conn.dialect.paramstyle == "qmark" else "%s"
    row_sql = "(" + ", ".join([str(int(rollout_id)), *[marker] * len(spec)]) + ")"
    full = n - n % ROWS_PER_STATEMENT
    cursor = conn.connection.cursor()
    try:
        if full:
            cursor.executemany(
                f"INSERT INTO {table} ({names}) VALUES "
                + ", ".join([row_sql] * ROWS_PER_STATEMENT),
                matrix[:full].reshape(-1, ROWS_PER_STATEMENT * len(spec)).tolist(),
            )
        if full < n:
            cursor.executemany(
                f"INSERT INTO {table} ({names}) VALUES {row_sql}", matrix[full:].tolist()
            )
    finally:
        cursor.close()


def sample_matrix(
    arrays: Mapping[str, Any], spec: tuple[tuple[str, str, bool], ...], table: str
) -> np.ndarray:
    """The sample columns as an object array (n, len(spec)) of Python scalars.

    Checks names, dtypes and lengths; NaN and missing nullable columns become None.
    """
    unknown = set(arrays) - {name for name, _, _ in spec}
    if unknown:
        raise ValueError(f"{table}: unknown columns {sorted(unknown)}")
    if "step" not in arrays:
        raise ValueError(f"{table}: column 'step' is required")
    n = len(np.asarray(arrays["step"]))
    matrix = np.empty((n, len(spec)), dtype=object)
    for j, (name, kind, nullable) in enumerate(spec):
        if name not in arrays or arrays[name] is None:
            if not nullable:
                raise ValueError(f"{table}: column {name!r} is required")
            matrix[:, j] = None
            continue
        array = np.asarray(arrays[name])
        if array.shape != (n,):
            raise ValueError(f"{table}: column {name!r} has shape {array.shape}, expected ({n},)")
        # Casting a typed array to object yields Python int/float/str/bool, which both
        # drivers bind natively (numpy scalars they do not all accept).
        matrix[:, j] = _checked(array, kind, name, table)
        if kind == "float":
            matrix[np.isnan(array), j] = None
    return matrix


def _checked(array: np.ndarray, kind: str, name: str, table: str) -> np.ndarray:
    expected = {"int": "iu", "str": "UO", "bool": "b", "float": "fiu"}[kind]
    if array.dtype.kind not in expected:
        raise ValueError(f"{table}: column {name!r} must be {kind}, got {array.dtype}")
    if kind == "int":
        return array.astype(np.int64, copy=False)
    if kind == "float":
        return array.astype(np.float64, copy=False)
    return array


def _float_or_none(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return None if value != value else value
