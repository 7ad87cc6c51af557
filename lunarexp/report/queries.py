"""SQL of the report: the queries the tables are built from.

Every query reads ``rollouts ro JOIN runs r ON r.id = ro.run_id`` restricted to each run's
home evaluation (its policy on its own ground; ``evaluations.home``) and by one
:class:`Filter` (:mod:`lunarexp.report.filters`), so a filter may name any (non-JSON)
column of either table; its ``--config`` conditions on the stored config are resolved to
run ids first (:func:`resolve_config`). The heavy
work, a pass over ``joint_samples``, is done once per rollout when it is written: its
partial sums ``(n, sum, sum of squares, max)`` are stored in ``rollout_moments``, which
:func:`rollout_power_partials` reads. The tables combine those partials by addition, so
they serve every grouping (contact x scenario, run x scenario, one rollout).

Units are those of the columns: N m, W, m, J; the per-step robot power is the sum over
the joints recorded at that step (12 for the report's robot).
"""

from __future__ import annotations

import json
from collections.abc import Iterable

import pandas as pd
from sqlalchemy import Connection, Integer, String, bindparam, text

from lunarexp.db.evaluations import home_evaluation_sql
from lunarexp.db.models import (
    SAMPLE_METRICS,  # noqa: F401  (re-exported: the docstrings name it)
    JSONDoc,
)
from lunarexp.db.moments import MOMENT_COLUMNS, moments_sql, rollout_moments_sql
from lunarexp.report.filters import (  # noqa: F401  (re-exported: the filter's old home)
    FILTER_COLUMNS,
    ConfigMatch,
    Filter,
    FilterError,
    parse_filter,
)

NO_FILTER = Filter()
"""The queries' default: every (home) rollout."""

_RUN_CONFIG_TYPES = {
    "id": Integer(),
    "contact": String(),
    "seed": Integer(),
    "config": JSONDoc,
    "study_name": String(),
    "trial_number": Integer(),
}


def run_configs(conn: Connection, run_ids: Iterable[int] | None = None) -> pd.DataFrame:
    """id, contact, seed, config (decoded dict), study_name and trial_number of the runs
    ``run_ids`` (every run when None), ordered by id."""
    sql = text(
        f"SELECT {', '.join(_RUN_CONFIG_TYPES)} FROM runs"
        + ("" if run_ids is None else " WHERE id IN :run_ids")
        + " ORDER BY id"
    )
    params = {}
    if run_ids is not None:
        sql = sql.bindparams(bindparam("run_ids", expanding=True))
        params["run_ids"] = [int(i) for i in run_ids] or [-1]
    rows = conn.execute(sql.columns(**_RUN_CONFIG_TYPES), params).mappings().all()
    frame = pd.DataFrame([dict(r) for r in rows], columns=list(_RUN_CONFIG_TYPES))
    frame["config"] = [json_document(c) for c in frame["config"]]
    return frame


def json_document(value) -> dict:
    """A JSON column as read by either backend: decoded (JSONB, or SQLite's JSON type), or
    the text of a column read untyped; {} for NULL."""
    if value is None:
        return {}
    return json.loads(value) if isinstance(value, str | bytes) else dict(value)


def resolve_config(conn: Connection, flt: Filter) -> Filter:
    """``flt`` with its ``--config`` conditions in its SQL, as the ids of the runs whose
    stored config meets all of them (a no-op without conditions or once resolved)."""
    if flt.resolved or not flt.config:
        return flt
    runs = run_configs(conn)
    kept = [
        rid
        for rid, cfg in zip(runs["id"], runs["config"], strict=True)
        if all(c.matches(cfg) for c in flt.config)
    ]
    return Filter(
        sql=flt.restricted(kept).sql,
        params=flt.params,
        source=flt.source,
        config=flt.config,
        resolved=True,
    )


def _selected(flt: Filter) -> str:
    # A run's rollouts on its own ground: other evaluations of its policy (another contact
    # model, soil, terrain) are not its results and would mix grounds in a table.
    if flt.config and not flt.resolved:
        raise ValueError("a filter with --config conditions: resolve_config() it first")
    return (
        f"FROM rollouts ro JOIN runs r ON r.id = ro.run_id "
        f"WHERE {home_evaluation_sql('ro')} AND {flt.sql}"
    )


TRAVERSAL_COLUMNS = (
    "distance_m",
    "total_energy_j",
    "mcot",
    "tracking_error",
    "net_tracking_error",
    "bottomed_fraction",
)
"""Per-traversal metric columns of ``rollouts`` that the tables summarise."""

OUTCOME_FLAGS = ("fell", "diverged")
"""Boolean columns of ``rollouts`` saying how a traversal ended early; the tables give the
fraction of traversals with each."""


def select_rollouts(conn: Connection, flt: Filter = NO_FILTER) -> pd.DataFrame:
    """One row per selected traversal, with its run's contact and seed, ordered by
    contact, scenario, seed, run and index."""
    flt = resolve_config(conn, flt)
    sql = f"""
        SELECT ro.id AS rollout_id, ro.run_id, r.contact, r.seed, ro.scenario,
               ro."index" AS traversal_index, ro.eval_seed, ro.dt_s, ro.duration_s,
               ro.distance_m, ro.mech_energy_j, ro.total_energy_j, ro.mcot,
               ro.tracking_error, ro.net_tracking_error, ro.fell, ro.diverged,
               ro.bottomed_fraction, ro.power_sampling
        {_selected(flt)}
        ORDER BY r.contact, ro.scenario, r.seed, ro.run_id, ro."index"
    """
    df = pd.read_sql(text(sql), conn, params=flt.params)
    for flag in OUTCOME_FLAGS:
        df[flag] = df[flag].astype("boolean")
    return df


def traversal_partials(conn: Connection, flt: Filter = NO_FILTER) -> pd.DataFrame:
    """Per run (``run_id``, with its ``contact``) and scenario, ``<metric>_n/_s/_ss/_max``
    of each per-traversal metric (:data:`TRAVERSAL_COLUMNS`, and :data:`OUTCOME_FLAGS` as
    0/1; NULL, not recorded, is left out), plus ``traversals`` (row count). Per run, so
    that the report can add them up per arm of an experiment family (sums add, maxima
    take the max)."""
    flt = resolve_config(conn, flt)
    parts = [moments_sql(f"ro.{col}", col) for col in TRAVERSAL_COLUMNS]
    parts += [
        moments_sql(f"CASE WHEN ro.{f} THEN 1 WHEN NOT ro.{f} THEN 0 END", f) for f in OUTCOME_FLAGS
    ]
    sql = f"""
        SELECT r.id AS run_id, r.contact, ro.scenario, CAST(COUNT(*) AS BIGINT) AS traversals,
               {", ".join(parts)}
        {_selected(flt)}
        GROUP BY r.id, r.contact, ro.scenario
        ORDER BY r.contact, ro.scenario, r.id
    """
    return pd.read_sql(text(sql), conn, params=flt.params)


def rollout_power_partials(conn: Connection, flt: Filter = NO_FILTER) -> pd.DataFrame:
    """Per selected rollout with joint samples, ``<metric>_n/_s/_ss/_max`` for
    :data:`SAMPLE_METRICS`, ordered by rollout.

    Read from ``rollout_moments``, written with each rollout; a selected rollout without
    a row there (one without joint samples, or written around the schema's back) is
    aggregated from ``joint_samples`` by the same definition (:mod:`lunarexp.db.moments`).
    """
    flt = resolve_config(conn, flt)
    return power_partials_of(conn, f"SELECT ro.id {_selected(flt)}", flt.params)


def power_partials_of(
    conn: Connection, rollout_ids: str, params: dict | None = None
) -> pd.DataFrame:
    """:func:`rollout_power_partials` of the rollouts of the subquery ``rollout_ids`` (a
    ``SELECT ro.id FROM rollouts ro ...`` with its bound ``params``), whatever their
    evaluation."""
    params = params or {}
    columns = ", ".join(f"m.{name}" for name in MOMENT_COLUMNS)
    stored = pd.read_sql(
        text(f"""
        SELECT m.rollout_id, {columns}
        FROM rollout_moments m
        WHERE m.rollout_id IN ({rollout_ids})
        ORDER BY m.rollout_id
    """),
        conn,
        params=params,
    )
    missing = f"""
        SELECT mr.id FROM rollouts mr WHERE mr.id IN ({rollout_ids})
        AND NOT EXISTS (SELECT 1 FROM rollout_moments m WHERE m.rollout_id = mr.id)
    """
    if not conn.execute(text(f"SELECT EXISTS ({missing})"), params).scalar_one():
        return stored
    aggregated = pd.read_sql(text(rollout_moments_sql(missing)), conn, params=params)
    if aggregated.empty:
        return stored
    if stored.empty:
        return aggregated.sort_values("rollout_id", ignore_index=True)
    return pd.concat([stored, aggregated]).sort_values("rollout_id", ignore_index=True)


def joint_series(conn: Connection, rollout_id: int) -> pd.DataFrame:
    """The joint samples of one rollout, ordered by step and joint."""
    sql = """
        SELECT step, joint, joint_kind, torque_nm, qdot_rad_s, power_mech_w, power_loss_w
        FROM joint_samples WHERE rollout_id = :rid ORDER BY step, joint
    """
    return pd.read_sql(text(sql), conn, params={"rid": int(rollout_id)})


def robot_power_series(conn: Connection, rollout_id: int) -> pd.DataFrame:
    """Per step of one rollout: ``mech_w`` and ``total_w``, W per robot (sums over joints)."""
    sql = """
        SELECT step, SUM(power_mech_w) AS mech_w, SUM(power_mech_w + power_loss_w) AS total_w
        FROM joint_samples WHERE rollout_id = :rid GROUP BY step ORDER BY step
    """
    return pd.read_sql(text(sql), conn, params={"rid": int(rollout_id)})


def foot_series(conn: Connection, rollout_id: int) -> pd.DataFrame:
    """The foot samples of one rollout, ordered by step and foot."""
    sql = """
        SELECT step, foot, contact, normal_force_n, slip_speed_m_s, sinkage_m,
               foot_x_m, foot_y_m, foot_z_m
        FROM foot_samples WHERE rollout_id = :rid ORDER BY step, foot
    """
    return pd.read_sql(text(sql), conn, params={"rid": int(rollout_id)})
