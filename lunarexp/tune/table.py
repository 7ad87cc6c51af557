"""A study's trials as a table: weights, scores and evaluation summary, one row a trial."""

from __future__ import annotations

import optuna
import pandas as pd

from lunarexp.tune.space import PARAM_PREFIX
from lunarexp.tune.study import BASE_TRIAL_ATTR, RESCORED_ATTR, SETUP_ATTR, trial_params

_ATTR_COLUMNS = (
    "score_rigid",
    "score_soft",
    "eval_net_tracking_error_rigid",
    "eval_net_tracking_error_soft",
    "eval_tracking_error_rigid",
    "eval_tracking_error_soft",
    "eval_fell_fraction_rigid",
    "eval_fell_fraction_soft",
    "run_id_rigid",
    "run_id_soft",
)
"""User attrs shown per trial: ``eval_net_tracking_error_*`` is the error the evaluation
objective charges, ``eval_tracking_error_*`` the gross one (docs/conventions.md)."""


def trials_table(study: optuna.Study) -> pd.DataFrame:
    """One row per trial, in trial order: ``trial``, ``state``, ``objective`` (the worst
    case of its values; NaN until complete), ``base`` (the ``--enqueue-base`` trial),
    ``rescored_from`` (``<study>#<trial>`` of a ``--enqueue-trials-of`` trial), the
    signed weight of every searched term (column ``w.<term>``), the trial's scores and
    evaluation summary (user attrs, NaN where absent) and ``error``."""
    space = (study.user_attrs.get(SETUP_ATTR) or {}).get("space", {}).get("terms", {})
    rows = []
    for t in study.get_trials(deepcopy=False):
        row = {
            "trial": t.number,
            "state": t.state.name,
            "objective": min(t.values) if t.values else float("nan"),
            "base": bool(t.user_attrs.get(BASE_TRIAL_ATTR, False)),
            "rescored_from": t.user_attrs.get(RESCORED_ATTR, ""),
        }
        params = trial_params(t)
        for term, entry in space.items():
            mag = params.get(PARAM_PREFIX + term)
            row[f"w.{term}"] = float("nan") if mag is None else entry["sign"] * float(mag)
        for key in _ATTR_COLUMNS:
            row[key] = t.user_attrs.get(key, float("nan"))
        row["error"] = (t.user_attrs.get("error") or "").split("\n")[0]
        rows.append(row)
    return pd.DataFrame(rows)
