"""The runs of a record: a listing (``lunarexp-runs``, the report's provenance), what
differs between their configs, and their training curves.

Runs are selected with the report's ``--where`` filter (:func:`parse_filter`) evaluated
over ``runs r LEFT JOIN rollouts ro``: a filter on runs columns lists every matching run,
those without rollouts (failed, still training) included; a filter that names rollouts
columns keeps the runs with at least one matching rollout; ``--config`` conditions keep
the runs whose stored config meets them. Rollouts are a run's home rollouts (its policy
on its own ground), as in the report's tables. Each run is listed with its experiment
family and experiment (:mod:`lunarexp.report.experiments`): the report compares the
runs of one family.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from datetime import datetime
from typing import Any

import pandas as pd
from sqlalchemy import Connection, Float, Integer, String, Text, bindparam, text

from lunarexp.db.evaluations import home_evaluation_sql
from lunarexp.db.models import JSONDoc, UTCDateTime
from lunarexp.report.experiments import flatten_config, soil_phase_config, with_keys
from lunarexp.report.queries import NO_FILTER, Filter, resolve_config

_LISTING_TYPES = {
    "id": Integer(),
    "contact": String(),
    "seed": Integer(),
    "status": String(),
    "config": JSONDoc,
    "code_version": String(),
    "host": String(),
    "created_at": UTCDateTime(),
    "started_at": UTCDateTime(),
    "finished_at": UTCDateTime(),
    "heartbeat_at": UTCDateTime(),
    "error": Text(),
    "parent_run_id": Integer(),
    "study_name": String(),
    "trial_number": Integer(),
    "iterations_done": Integer(),
    "rollouts": Integer(),
    "package_versions": JSONDoc,
    "machine": JSONDoc,
}


def run_listing(
    conn: Connection, flt: Filter = NO_FILTER, run_ids: Iterable[int] | None = None
) -> pd.DataFrame:
    """One row per selected run (``flt``, and among ``run_ids`` when given), ordered by id.

    Columns: the runs columns id, contact, seed, status, config (dict), package_versions
    (dict), machine (dict, empty before schema 6), code_version, host, created_at,
    started_at, finished_at, heartbeat_at (UTC, aware), error (full text), parent_run_id,
    study_name, trial_number; and
    ``iterations_done`` (highest iteration in ``train_iterations``, 0 without any),
    ``iterations_planned`` (the config's ``scale.iterations``), ``wall_time_s`` (start to
    finish, or to the last heartbeat while running; NaN before the start), ``rollouts``
    (count), ``family`` and ``experiment`` (:func:`lunarexp.report.experiments.run_keys`).
    """
    flt = resolve_config(conn, flt)
    ids_sql, params = "", dict(flt.params)
    if run_ids is not None:
        ids_sql, params["run_ids"] = "AND r.id IN :run_ids", [int(i) for i in run_ids]
        if not params["run_ids"]:
            return pd.DataFrame(
                columns=[
                    *_LISTING_TYPES,
                    "iterations_planned",
                    "wall_time_s",
                    "family",
                    "experiment",
                ]
            )
    sql = text(f"""
        SELECT r.id, r.contact, r.seed, r.status, r.config, r.package_versions, r.machine,
               r.code_version,
               r.host, r.created_at, r.started_at, r.finished_at, r.heartbeat_at, r.error,
               r.parent_run_id, r.study_name, r.trial_number,
               (SELECT MAX(ti.iteration) FROM train_iterations ti WHERE ti.run_id = r.id)
                   AS iterations_done,
               (SELECT COUNT(*) FROM rollouts x WHERE x.run_id = r.id
                    AND {home_evaluation_sql("x")}) AS rollouts
        FROM runs r
        WHERE r.id IN (SELECT r.id FROM runs r LEFT JOIN rollouts ro ON ro.run_id = r.id
                           AND {home_evaluation_sql("ro")}
                       WHERE {flt.sql}) {ids_sql}
        ORDER BY r.id
    """)
    if run_ids is not None:
        sql = sql.bindparams(bindparam("run_ids", expanding=True))
    rows = conn.execute(sql.columns(**_LISTING_TYPES), params).mappings().all()
    frame = pd.DataFrame([dict(r) for r in rows], columns=list(_LISTING_TYPES))
    frame["config"] = [_as_dict(c) for c in frame["config"]]
    frame["package_versions"] = [_as_dict(c) for c in frame["package_versions"]]
    frame["machine"] = [_as_dict(c) for c in frame["machine"]]
    frame["iterations_done"] = frame["iterations_done"].fillna(0).astype(int)
    frame["iterations_planned"] = [_planned_iterations(c) for c in frame["config"]]
    frame["wall_time_s"] = [_wall_time_s(r) for r in frame.itertuples(index=False)]
    return with_keys(frame)


def listing_display(runs: pd.DataFrame) -> pd.DataFrame:
    """The listing as a reader wants it: one string column per item, the first line of
    each error, times to the second (UTC)."""
    return pd.DataFrame(
        {
            "id": runs["id"].astype(int).astype(str),
            "contact": runs["contact"],
            "seed": runs["seed"].astype(int).astype(str),
            "status": runs["status"],
            "iterations": [
                f"{d}/{'?' if p is None else p}"
                for d, p in zip(runs["iterations_done"], runs["iterations_planned"], strict=True)
            ],
            "wall time": runs["wall_time_s"].map(format_duration),
            "parent": runs["parent_run_id"].map(_id_or_blank),
            "study/trial": [
                _study_trial(s, t)
                for s, t in zip(runs["study_name"], runs["trial_number"], strict=True)
            ],
            "family": runs["family"],
            "experiment": runs["experiment"],
            "created (UTC)": runs["created_at"].map(_utc_text),
            "error": runs["error"].map(first_line),
        }
    )


def listing_records(runs: pd.DataFrame) -> list[dict[str, Any]]:
    """The listing as JSON-ready records (ISO 8601 times, the first line of each error)."""
    records = []
    for r in runs.itertuples(index=False):
        records.append(
            {
                "id": int(r.id),
                "contact": r.contact,
                "seed": int(r.seed),
                "status": r.status,
                "iterations_done": int(r.iterations_done),
                "iterations_planned": r.iterations_planned,
                "wall_time_s": None
                if math.isnan(r.wall_time_s)
                else round(float(r.wall_time_s), 3),
                "parent_run_id": _int_or_none(r.parent_run_id),
                "study_name": _str_or_none(r.study_name),
                "trial_number": _int_or_none(r.trial_number),
                "created_at": r.created_at.isoformat() if _present(r.created_at) else None,
                "code_version": _str_or_none(r.code_version),
                "rollouts": int(r.rollouts),
                "family": r.family,
                "experiment": r.experiment,
                "error": first_line(r.error) or None,
            }
        )
    return records


def config_differences(configs: Mapping[int, Mapping[str, Any]]) -> pd.DataFrame:
    """Config keys (dotted paths) whose values are not the same in every run, one row per
    key, one column per run (``run <id>``); a key a run lacks shows as "(absent)"."""
    flat = {rid: flatten_config(cfg) for rid, cfg in configs.items()}
    keys = sorted(set().union(*flat.values())) if flat else []
    rows = {}
    for key in keys:
        values = [
            json.dumps(f[key], sort_keys=True, default=str) if key in f else None
            for f in flat.values()
        ]
        if len(set(values)) > 1:
            rows[key] = {
                f"run {rid}": "(absent)" if v is None else v.strip('"')
                for rid, v in zip(flat, values, strict=True)
            }
    frame = pd.DataFrame.from_dict(rows, orient="index", columns=[f"run {rid}" for rid in flat])
    frame.index.name = "config key"
    return frame


def package_differences(versions: Mapping[int, Mapping[str, Any] | None]) -> pd.DataFrame:
    """One row per package: each version seen and the runs that used it."""
    rows = []
    packages = sorted(set().union(*[set(v or {}) for v in versions.values()])) if versions else []
    for package in packages:
        used: dict[str, list[int]] = {}
        for rid, v in versions.items():
            used.setdefault(str((v or {}).get(package)), []).append(rid)
        text_ = "; ".join(
            f"{version} ("
            f"{'all runs' if len(rids) == len(versions) else 'runs ' + ', '.join(map(str, rids))})"
            for version, rids in used.items()
        )
        rows.append({"package": package, "version (runs)": text_})
    return pd.DataFrame(rows, columns=["package", "version (runs)"])


TRAINING_COLUMNS = ("mean_reward", "mean_episode_length", "terrain_difficulty", "reward_curriculum")
TRAINING_EXTRAS = ("action_std",)
"""Keys of ``train_iterations.extra`` that :func:`training_curves` returns as columns
(NaN where an iteration lacks them): ``action_std``, the policy's exploration noise
(mean over the actions of the Gaussian's standard deviation)."""


def training_curves(conn: Connection, run_ids: Iterable[int]) -> pd.DataFrame:
    """``train_iterations`` of the runs: run_id, iteration, :data:`TRAINING_COLUMNS` and
    :data:`TRAINING_EXTRAS`, ordered by run and iteration."""
    sql = text(f"""
        SELECT run_id, iteration, {", ".join(TRAINING_COLUMNS)}, extra
        FROM train_iterations WHERE run_id IN :run_ids ORDER BY run_id, iteration
    """).bindparams(bindparam("run_ids", expanding=True))
    typed = sql.columns(
        run_id=Integer(),
        iteration=Integer(),
        extra=JSONDoc,
        **{c: Float() for c in TRAINING_COLUMNS},
    )
    rows = conn.execute(typed, {"run_ids": [int(i) for i in run_ids] or [-1]}).mappings().all()
    records = [
        {
            **{k: v for k, v in r.items() if k != "extra"},
            **{k: _number((r["extra"] or {}).get(k)) for k in TRAINING_EXTRAS},
        }
        for r in rows
    ]
    return pd.DataFrame(
        records, columns=["run_id", "iteration", *TRAINING_COLUMNS, *TRAINING_EXTRAS]
    )


def _number(value) -> float:
    return float(value) if isinstance(value, int | float) else float("nan")


def reward_term_curves(conn: Connection, run_ids: Iterable[int]) -> pd.DataFrame:
    """``train_reward_terms`` of the runs: run_id, iteration, term, value (per-step mean
    of the weighted term over the iteration), ordered by run, term and iteration."""
    sql = text("""
        SELECT run_id, iteration, term, value FROM train_reward_terms
        WHERE run_id IN :run_ids ORDER BY run_id, term, iteration
    """).bindparams(bindparam("run_ids", expanding=True))
    typed = sql.columns(run_id=Integer(), iteration=Integer(), term=String(), value=Float())
    rows = conn.execute(typed, {"run_ids": [int(i) for i in run_ids] or [-1]}).mappings().all()
    return pd.DataFrame([dict(r) for r in rows], columns=["run_id", "iteration", "term", "value"])


def first_line(error: str | None) -> str:
    """The first non-blank line of an error text ("" for none)."""
    if not isinstance(error, str):
        return ""
    return next((line.strip() for line in error.splitlines() if line.strip()), "")


def format_duration(seconds: float) -> str:
    """``h:mm:ss`` (``m:ss`` under an hour); "" for NaN."""
    if seconds is None or not math.isfinite(seconds):
        return ""
    total = int(round(seconds))
    hours, rest = divmod(total, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"


def machine_label(machine: Mapping[str, Any]) -> str:
    """A run's ``machine`` in a few words, e.g. ``AMD EPYC (AVX512, 2 CPUs)``; empty where
    the run recorded none."""
    if not machine:
        return ""
    cpus = machine.get("cpus")
    extra = [x for x in (machine.get("torch_cpu_capability"), cpus and f"{cpus} CPUs") if x]
    return (machine.get("cpu") or "unknown CPU") + (f" ({', '.join(extra)})" if extra else "")


def _as_dict(value: Any) -> dict[str, Any]:
    if isinstance(value, str):
        value = json.loads(value)
    return dict(value) if isinstance(value, Mapping) else {}


def _planned_iterations(config: Mapping[str, Any]) -> int | None:
    """``scale.iterations``; a soil phase's (a granular run's, or the rigid control's)
    ``scale.soft_iterations`` where set."""
    scale = config.get("scale")
    if not isinstance(scale, Mapping):
        return None
    value = scale.get("iterations")
    if scale.get("soft_iterations") is not None and soil_phase_config(config):
        value = scale["soft_iterations"]
    return int(value) if isinstance(value, (int, float)) else None


def _wall_time_s(run: Any) -> float:
    end = (
        run.finished_at
        if _present(run.finished_at)
        else (run.heartbeat_at if run.status == "running" else None)
    )
    if not (_present(run.started_at) and _present(end)):
        return math.nan
    return (end - run.started_at).total_seconds()


def _present(value: Any) -> bool:
    return value is not None and not pd.isna(value)


def _utc_text(value: datetime | None) -> str:
    return value.strftime("%Y-%m-%d %H:%M:%S") if _present(value) else ""


def _int_or_none(value: Any) -> int | None:
    return None if value is None or pd.isna(value) else int(value)


def _str_or_none(value: Any) -> str | None:
    return None if value is None or (not isinstance(value, str) and pd.isna(value)) else str(value)


def _id_or_blank(value: Any) -> str:
    return "" if value is None or pd.isna(value) else str(int(value))


def _study_trial(study: Any, trial: Any) -> str:
    if _str_or_none(study) is None:
        return ""
    return f"{study}/{'' if _int_or_none(trial) is None else int(trial)}"
