"""The study: its checks, the overrides of its runs, its sampler and pruner, its best trial.

A study is created once under its name and resumed under it (``load_if_exists``); a
resume with a changed setup (other overrides, space or objective) is refused rather than
mix incomparable trials. The setup is kept as the study's user attr :data:`SETUP_ATTR`,
which export reads too.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
import optuna
from optuna.trial import FrozenTrial
from sqlalchemy.engine import make_url

from lunarexp.config import compose, config_hash, quoted_override
from lunarexp.db.location import results_folder
from lunarexp.tune.settings import TuneError, TuneSettings
from lunarexp.tune.space import SearchSpace, load_space
from lunarexp.tune.storage import open_storage

SETUP_ATTR = "lunarexp_setup"
"""Study user attr: what the trials were run with (checked on resume, used by export)."""
_STUDY_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")
# Overrides the tuner sets itself: the user must not set them too.
_OWNED_GROUPS = ("reward=", "contact=", "db.url=", "db=")


def check_settings(settings: TuneSettings) -> SearchSpace:
    """Refuse overrides the tuner owns and bad names; returns the parsed space."""
    if not settings.study or set(settings.study) - _STUDY_NAME_CHARS:
        raise TuneError(
            f"study name {settings.study!r}: use letters, digits, '_' and '-' only "
            "(it names the exported preset reward=tuned_<study>)"
        )
    if settings.objective not in ("training", "evaluation"):
        raise TuneError(f"objective {settings.objective!r}: use training or evaluation")
    for name in ("fall_penalty", "step_penalty"):
        value = getattr(settings, name)
        if not (math.isfinite(value) and value >= 0):
            raise TuneError(f"--{name.replace('_', '-')} {value}: must be a number >= 0")
    for ov in settings.overrides:
        key = ov.lstrip("+~")
        if key.startswith(_OWNED_GROUPS) or key.startswith("reward.weights."):
            raise TuneError(
                f"override {ov!r}: the tuner sets the reward preset (the space's base), the "
                f"weights, the contact presets (--soft-contact) and db.url (--db) itself"
            )
    return load_space(settings.space)


def run_overrides(settings: TuneSettings, space: SearchSpace, workers: int = 1) -> list[str]:
    """Overrides of every run of the study, before the trial's weights. Unless the
    overrides say otherwise, the runs keep their artifacts beside a SQLite ``--db``
    (``results_dir`` = the file's folder), not under the working directory."""
    user_keys = {ov.lstrip("+~").split("=", 1)[0] for ov in settings.overrides}
    threads = max(1, (os.cpu_count() or 1) // max(1, workers))
    defaults = {
        "runtime.torch_threads": threads,
        "runtime.sim_threads": threads,
        "runtime.progress": "false",
    }
    folder = results_folder(settings.db_url)
    beside_db = (
        [quoted_override("results_dir", str(folder))]
        if folder is not None and "results_dir" not in user_keys
        else []
    )
    return (
        [
            f"reward={space.base}",
            f"contact={settings.soft_contact}",
            quoted_override("db.url", settings.db_url),
            *beside_db,
        ]
        + [f"{k}={v}" for k, v in defaults.items() if k not in user_keys]
        + list(settings.overrides)
    )


def _setup(settings: TuneSettings, space: SearchSpace) -> dict[str, Any]:
    cfg = compose(run_overrides(settings, space))
    return {
        "config_hash": config_hash(cfg),
        "space": space.to_dict(),
        "space_name": space.name,
        "soft_contact": settings.soft_contact,
        "multi_objective": settings.multi_objective,
        "objective": settings.objective,
        "fall_penalty": settings.fall_penalty,
        "step_penalty": settings.step_penalty if settings.objective == "evaluation" else 0.0,
        "overrides": list(settings.overrides),
    }


def _directions(settings: TuneSettings) -> list[str]:
    return ["maximize", "maximize"] if settings.multi_objective else ["maximize"]


def make_sampler(settings: TuneSettings, worker: int, n_done: int) -> optuna.samplers.BaseSampler:
    """TPE with a constant liar (parallel workers do not all sample near the same point).

    The seed mixes in the worker and the trials already in the study: a resumed study with
    the same seed would otherwise replay its first samples, whose runs are then served
    from the database instead of exploring.
    """
    seed = None
    if settings.sampler_seed is not None:
        seq = np.random.SeedSequence([settings.sampler_seed, worker, n_done])
        seed = int(seq.generate_state(1)[0])
    return optuna.samplers.TPESampler(seed=seed, constant_liar=True)


def make_pruner(settings: TuneSettings) -> optuna.pruners.BasePruner:
    """The settings' pruner; none for a multi-objective study (Optuna cannot prune one)."""
    if settings.pruner == "none" or settings.multi_objective:
        return optuna.pruners.NopPruner()
    if settings.pruner == "median":
        return optuna.pruners.MedianPruner(
            n_startup_trials=settings.n_startup_trials, n_warmup_steps=settings.n_warmup_steps
        )
    raise TuneError(f"pruner {settings.pruner!r}: use median or none")


def create_or_load(settings: TuneSettings) -> optuna.Study:
    """Create the study, or load it and check it was run with the same setup."""
    space = check_settings(settings)
    setup = _setup(settings, space)
    storage = open_storage(settings.db_url, settings.heartbeat_s)
    study = optuna.create_study(
        storage=storage,
        study_name=settings.study,
        directions=_directions(settings),
        load_if_exists=True,
    )
    stored = study.user_attrs.get(SETUP_ATTR)
    if stored is None:
        study.set_user_attr(SETUP_ATTR, setup)
        return study
    # Studies made before these were recorded scored their training curves, charged 0.5
    # per fall and nothing for shuffling.
    stored = {"objective": "training", "fall_penalty": 0.5, "step_penalty": 0.0, **stored}
    changed = [
        k
        for k in (
            "config_hash",
            "space",
            "soft_contact",
            "multi_objective",
            "objective",
            "fall_penalty",
            "step_penalty",
        )
        if stored.get(k) != setup[k]
    ]
    if changed:
        raise TuneError(
            f"study {settings.study!r} exists with another {', '.join(changed)} "
            "(its trials would not compare with new ones); resume it with its "
            "original options or start a new --study"
        )
    return study


def load_study(db_url: str, study_name: str) -> optuna.Study:
    """An existing study, to read (no heartbeat); TuneError when there is none."""
    try:
        return optuna.load_study(
            study_name=study_name, storage=open_storage(db_url, heartbeat_s=None)
        )
    except KeyError as exc:
        raise TuneError(
            f"no study {study_name!r} in {make_url(db_url).render_as_string(hide_password=True)}"
        ) from exc


BASE_TRIAL_ATTR = "base_weights"
"""User attr (True) of the trial :func:`enqueue_base` queued."""


def base_params(settings: TuneSettings, space: SearchSpace) -> dict[str, float]:
    """The Optuna params (weight magnitudes) of the weights every run composes before a
    trial's: the space's base preset under the study's overrides. Raises TuneError for a
    weight outside its range or of the wrong sign (the study could never sample it)."""
    weights = compose(run_overrides(settings, space)).reward.weights
    params = {}
    for r in space.ranges:
        w = float(weights.get(r.term, 0.0))
        if w * r.sign <= 0 or not r.low <= abs(w) <= r.high:
            raise TuneError(
                f"--enqueue-base: the composed weight of {r.term} is {w}, outside "
                f"the space {space.name!r}'s range {r.sign:+d} x [{r.low}, {r.high}]"
            )
        params[r.param] = abs(w)
    return params


def enqueue_base(study: optuna.Study, settings: TuneSettings, space: SearchSpace) -> bool:
    """Queue the base weights as a trial unless the study already has that trial (a
    resumed study does not run it twice); returns whether it queued one."""
    if any(t.user_attrs.get(BASE_TRIAL_ATTR) for t in study.get_trials(deepcopy=False)):
        return False
    study.enqueue_trial(base_params(settings, space), user_attrs={BASE_TRIAL_ATTR: True})
    return True


def trial_params(t: FrozenTrial) -> dict[str, Any]:
    """A trial's params; for a queued (WAITING) trial, those it was queued with."""
    return t.params or t.system_attrs.get("fixed_params", {})


RESCORED_ATTR = "rescored_from"
"""User attr (``<study>#<trial>``) of a trial :func:`enqueue_trials_of` queued."""


def enqueue_trials_of(study: optuna.Study, settings: TuneSettings, source: str) -> int:
    """Queue the weights of every completed trial of the study ``source`` (same database,
    same runs and space) that this study has not queued yet; returns how many. Their runs
    are in the database, so the trials are scored under this study's objective without
    training again. Raises TuneError when ``source`` trained under another setup."""
    other = load_study(settings.db_url, source)
    mine, theirs = study.user_attrs.get(SETUP_ATTR, {}), other.user_attrs.get(SETUP_ATTR, {})
    for key in ("config_hash", "space", "soft_contact"):
        if mine.get(key) != theirs.get(key):
            raise TuneError(
                f"--enqueue-trials-of {source}: that study was run with another "
                f"{key}, so its runs are not this study's to score"
            )
    have = [trial_params(t) for t in study.get_trials(deepcopy=False)]
    queued = 0
    for t in other.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)):
        if t.params not in have:
            study.enqueue_trial(t.params, user_attrs={RESCORED_ATTR: f"{source}#{t.number}"})
            have.append(t.params)
            queued += 1
    return queued


def best_trial(study: optuna.Study) -> FrozenTrial:
    """The best trial; for a Pareto front, the front's trial with the best worst case."""
    front = study.best_trials
    if not front:
        raise TuneError(f"study {study.study_name!r} has no completed trial")
    return max(front, key=worst_case)


def worst_case(t: FrozenTrial) -> float:
    """A completed trial's lowest objective value (its only one, single-objective)."""
    return min(t.values)
