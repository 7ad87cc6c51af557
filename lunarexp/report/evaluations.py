"""SQL of the cross-evaluation reports: every policy on every ground it was evaluated on.

A rollout belongs to one evaluation (``evaluations``, schema 5) of the policy of run
``run_id``; one without an evaluation (written before schema 5, or outside one) counts as
its run's home evaluation. :func:`evaluated_rollouts` reads the rollouts of completed
evaluations with the ground the policy was trained on (its run's contact preset and
zeta) and the ground it walked (the evaluation's), the evaluation's override keys, and
each rollout's mean sinkage; :func:`per_policy_means` averages them per policy, ground
and scenario. The transfer matrix (:mod:`lunarexp.report.tables.transfer`) and the zeta
sensitivity (:mod:`lunarexp.report.tables.zeta`) are pandas over these frames.

A ground is a contact preset name and, for granular contact, its zeta (N/m^3; NaN on
rigid ground). Units are those of the columns: m, J; falls as fractions.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pandas as pd
from sqlalchemy import Connection, text

from lunarexp.report.queries import (
    NO_FILTER,
    Filter,
    json_document,
    power_partials_of,
    resolve_config,
)

EVALUATION_METRICS = ("fell", "net_tracking_error", "total_energy_j", "mcot", "mean_sinkage_m")
"""Per-traversal metrics the cross-evaluation reports summarise (``fell`` as 0/1)."""

_KEYS = [
    "run_id",
    "seed",
    "trained_on",
    "trained_zeta",
    "evaluation_id",
    "home",
    "evaluated_on",
    "eval_kind",
    "eval_zeta",
    "override_keys",
    "scenario",
]


def config_zeta(config: dict) -> float:
    """The granular contact's zeta of a resolved config, N/m^3; NaN for rigid contact."""
    contact = config.get("contact") or {}
    zeta = contact.get("zeta")
    if contact.get("kind") in (None, "rigid") or zeta is None:
        return math.nan
    return float(zeta)


def config_kind(config: dict) -> str:
    """The contact model kind of a resolved config (``rigid``, ``rft``, ``rft3d``)."""
    return str((config.get("contact") or {}).get("kind") or "rigid")


def override_keys(overrides: list[str] | None) -> tuple[str, ...]:
    """The key (or group) each ``key=value`` override sets, sorted (``contact``,
    ``contact.zeta``); empty for a home evaluation."""
    return tuple(sorted(o.split("=", 1)[0].lstrip("+~") for o in overrides or ()))


def evaluated_rollouts(conn: Connection, flt: Filter = NO_FILTER) -> pd.DataFrame:
    """One row per rollout of a completed evaluation (or of none: home) selected by
    ``flt`` (columns of ``runs`` and ``rollouts``): policy run, seed, trained and
    evaluated ground (preset name ``evaluated_on`` and model kind ``eval_kind``), whether it
    is the home evaluation, override keys, scenario, index
    and :data:`EVALUATION_METRICS`; ``mean_sinkage_m`` is the mean sinkage of the foot
    samples with the foot in the soil (sinkage > 0), NaN on rigid ground."""
    flt = resolve_config(conn, flt)
    sql = f"""
        SELECT ro.id AS rollout_id, ro.run_id, r.seed, r.contact AS trained_on,
               r.config AS run_config, ro.evaluation_id,
               e.contact AS eval_contact, e.home AS eval_home, e.overrides,
               e.eval_config, ro.scenario, ro."index" AS traversal_index,
               CASE WHEN ro.fell THEN 1.0 WHEN NOT ro.fell THEN 0.0 END AS fell,
               ro.net_tracking_error, ro.total_energy_j, ro.mcot,
               (SELECT AVG(fs.sinkage_m) FROM foot_samples fs
                WHERE fs.rollout_id = ro.id AND fs.sinkage_m > 0) AS mean_sinkage_m
        FROM rollouts ro JOIN runs r ON r.id = ro.run_id
        LEFT JOIN evaluations e ON e.id = ro.evaluation_id
        WHERE (ro.evaluation_id IS NULL OR e.status = 'completed') AND {flt.sql}
        ORDER BY ro.run_id, ro.evaluation_id, ro.scenario, ro."index"
    """
    raw = pd.read_sql(text(sql), conn, params=flt.params)
    run_configs = raw["run_config"].map(json_document)
    eval_configs = [
        json_document(e) if pd.notna(eid) else run
        for e, eid, run in zip(raw["eval_config"], raw["evaluation_id"], run_configs, strict=True)
    ]
    home = raw["evaluation_id"].isna() | raw["eval_home"].fillna(False).astype(bool)
    out = raw.drop(
        columns=["run_config", "eval_config", "eval_contact", "eval_home", "overrides"]
    ).assign(
        trained_zeta=[config_zeta(c) for c in run_configs],
        evaluated_on=raw["eval_contact"].where(raw["evaluation_id"].notna(), raw["trained_on"]),
        eval_kind=[config_kind(c) for c in eval_configs],
        eval_zeta=[config_zeta(c) for c in eval_configs],
        home=home.to_numpy(),
        override_keys=[
            () if h else override_keys(_overrides(o))
            for h, o in zip(home, raw["overrides"], strict=True)
        ],
        evaluation_id=raw["evaluation_id"].fillna(-1).astype("int64"),
    )
    return out[["rollout_id", *_KEYS, "traversal_index", *EVALUATION_METRICS]]


def _overrides(value: Any) -> list[str]:
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return []
    return json.loads(value) if isinstance(value, str | bytes) else list(value)


def per_policy_means(rollouts: pd.DataFrame) -> pd.DataFrame:
    """One row per policy run, evaluation and scenario: the mean over its traversals of
    each :data:`EVALUATION_METRICS` (NaN values left out) and ``traversals``. An
    evaluation id of -1 is a run's rollouts written outside any evaluation (home)."""
    grouped = rollouts.groupby(_KEYS, dropna=False, sort=True)
    means = grouped[list(EVALUATION_METRICS)].mean()
    return means.assign(traversals=grouped.size()).reset_index()


def policy_evaluations(conn: Connection, run_ids: list[int]) -> pd.DataFrame:
    """One row per evaluation of the policies of ``run_ids``, any status: id,
    policy_run_id, contact (the ground walked), home, overrides (a list) and status."""
    ids = ", ".join(str(int(i)) for i in run_ids) or "-1"
    raw = pd.read_sql(
        text(f"""
        SELECT id, policy_run_id, contact, home, overrides, status FROM evaluations
        WHERE policy_run_id IN ({ids}) ORDER BY id
    """),
        conn,
    )
    return raw.assign(
        home=raw["home"].astype(bool), overrides=[_overrides(o) for o in raw["overrides"]]
    )


def _rollouts_of(evaluation_ids: list[int]) -> str:
    ids = ", ".join(str(int(i)) for i in evaluation_ids) or "-1"
    return f"SELECT ro.id FROM rollouts ro WHERE ro.evaluation_id IN ({ids})"


def evaluation_rollouts(conn: Connection, evaluation_ids: list[int]) -> pd.DataFrame:
    """One row per rollout of the evaluations ``evaluation_ids``, with the columns of
    :func:`lunarexp.report.queries.select_rollouts` less the run's (plus its
    ``evaluation_id``), ordered by evaluation, scenario and index."""
    df = pd.read_sql(
        text(f"""
        SELECT ro.id AS rollout_id, ro.run_id, ro.evaluation_id, ro.scenario,
               ro."index" AS traversal_index, ro.eval_seed, ro.dt_s, ro.duration_s,
               ro.distance_m, ro.mech_energy_j, ro.total_energy_j, ro.mcot,
               ro.tracking_error, ro.net_tracking_error, ro.fell, ro.diverged,
               ro.bottomed_fraction, ro.power_sampling
        FROM rollouts ro WHERE ro.id IN ({_rollouts_of(evaluation_ids)})
        ORDER BY ro.evaluation_id, ro.scenario, ro."index"
    """),
        conn,
    )
    for flag in ("fell", "diverged"):
        df[flag] = df[flag].astype("boolean")
    return df


def evaluation_power_partials(conn: Connection, evaluation_ids: list[int]) -> pd.DataFrame:
    """:func:`lunarexp.report.queries.rollout_power_partials` of the rollouts of the
    evaluations ``evaluation_ids``."""
    return power_partials_of(conn, _rollouts_of(evaluation_ids))
