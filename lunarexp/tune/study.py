"""Reward-weight search with Optuna: weights that converge under rigid *and* granular contact.

A trial samples the weights of the search space (:mod:`lunarexp.tune.space`), trains the
rigid run, then the soft run from the rigid run's checkpoint (the pipeline's transfer),
and scores each by how well it tracks its commands without falling
(:func:`convergence_score`). The objective is ``min(score_rigid, score_soft)``: a max-min
objective rejects a set that converges for one contact model only, the report's failure
mode (rigid-tuned weights failing on soil), which a mean would let through whenever the
other model scores high enough. ``multi_objective`` instead keeps both scores and lets
Optuna build the Pareto front; export then picks the front's best worst case.

Storage: the study lives in the results database itself, through Optuna's RDB storage on
the same URL (``optuna-dashboard <URL>`` shows it); each trial's two ``runs`` rows carry
``study_name`` and ``trial_number``, and the trial carries their ids (user attrs
``run_id_rigid``, ``run_id_soft``), so a trial joins its runs either way.

What is safe where:

- SQLite: a few worker processes on one machine (``--workers`` up to about the core
  count). The file is in WAL mode (set by lunarexp's engine), Optuna's connections wait up
  to 60 s for the lock, and every Optuna transaction takes the write lock up front
  (``BEGIN IMMEDIATE``) so none fails half-way on a lock upgrade; transactions are short
  (a trial's bookkeeping; training writes one iteration at a time).
- Heavy parallelism, or workers on several hosts (SQLite over NFS loses locks):
  PostgreSQL, ``--db postgresql+psycopg://user:pw@host/db``; nothing else changes.

Robustness: a stopped study resumes under the same name (``load_if_exists``) and refuses
a changed setup (other overrides, space or objective) rather than mix incomparable
trials. Each running trial beats a heartbeat; a trial whose worker died (SIGKILL, lost
host) is marked FAIL when any worker next starts a trial, and re-queued once with the
same weights, whose runs then resume from their checkpoints. A trial whose training
raises is FAIL with user attr ``error`` and the worker goes on; SIGTERM / Ctrl-C stops
the worker: the trial is FAIL, its runs are marked interrupted, and its weights are queued
so that the next start resumes those runs.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import yaml
from optuna.trial import FrozenTrial, TrialState
from sqlalchemy import Engine, event, select
from sqlalchemy.engine import make_url

from lunarexp.tune.space import SearchSpace, load_space, parse_space, weight_overrides

TRACKING_TERMS = ("track_lin_vel", "track_yaw_rate")
"""Reward terms whose weighted per-step value, over its maximum, is the tracking score."""
SETUP_ATTR = "lunarexp_setup"
"""Study user attr: what the trials were run with (checked on resume, used by export)."""
SQLITE_TIMEOUT_S = 60.0
"""How long an Optuna connection waits for SQLite's write lock."""
_STUDY_NAME_CHARS = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-")
# Overrides the tuner sets itself: the user must not set them too.
_OWNED_GROUPS = ("reward=", "contact=", "db.url=", "db=")


class TuneError(ValueError):
    """A study that cannot be run or exported as asked."""


@dataclass(frozen=True)
class TuneSettings:
    """What a study runs; every worker process gets a copy."""

    db_url: str
    """Results database URL; the Optuna study is stored in the same database."""
    study: str
    """Study name (letters, digits, ``_``, ``-``): also the exported preset's suffix."""
    overrides: tuple[str, ...] = ()
    """Hydra overrides applied to every run (scale, terrain, seed, results_dir, ...)."""
    space: str = "report"
    """Search space name (``conf/tune/<space>.yaml``) or path."""
    soft_contact: str = "soft"
    """Contact preset of the soft run; the rigid run is its twin (``contact=rigid``)."""
    multi_objective: bool = False
    """Maximise (score_rigid, score_soft) as a Pareto front instead of their minimum."""
    pruner: str = "median"
    """``median`` (Optuna MedianPruner on the rigid run's running score) or ``none``."""
    n_startup_trials: int = 5
    """Trials that run to the end before the median pruner may prune."""
    n_warmup_steps: int = 0
    """Iterations of a trial before the median pruner may prune it."""
    heartbeat_s: int = 60
    """Trial heartbeat period; a trial silent for twice this is failed and re-queued."""
    tail_fraction: float = 0.2
    """Fraction of the last training iterations a score averages over."""
    fall_penalty: float = 0.5
    """Score lost per fall per full-length episode (capped at one fall)."""
    sampler_seed: int | None = None
    """TPE seed, mixed with the worker index and the study's trial count; None: random."""


# ----------------------------------------------------------------------------- scoring
@dataclass(frozen=True)
class ScoreSpec:
    """What turns a run's training curve into its convergence score (see
    :func:`convergence_score`)."""

    tracking_weights: Mapping[str, float]
    """Weights of the tracking terms; their kernels are at most 1 per step."""
    dt_s: float
    """Factor each term was multiplied by: the control period, or 1 without scale_by_dt."""
    env_steps_per_iteration: int
    episode_steps: int
    """Control steps of a full-length episode."""
    tail_fraction: float = 0.2
    fall_penalty: float = 0.5

    @property
    def max_tracking_per_step(self) -> float:
        return sum(self.tracking_weights.values()) * self.dt_s


@dataclass(frozen=True)
class IterationStats:
    """One training iteration as the score sees it."""

    terms: Mapping[str, float]
    """Per-step weighted mean of each reward term (``train_reward_terms.value``)."""
    failures: float
    """Terminations (falls, undesired contacts) plus divergence resets in the iteration."""

    @classmethod
    def from_row(cls, terms: Mapping[str, float] | None, extra: Mapping[str, Any] | None):
        extra = extra or {}
        failures = float(extra.get("terminations", 0.0)) + float(extra.get("divergence_resets", 0.0))
        return cls(terms=dict(terms or {}), failures=failures)


def score_spec(cfg, tail_fraction: float = 0.2, fall_penalty: float = 0.5) -> ScoreSpec:
    """The :class:`ScoreSpec` of a run config."""
    weights = {t: float(cfg.reward.weights.get(t, 0.0)) for t in TRACKING_TERMS}
    if sum(weights.values()) <= 0:
        raise TuneError(f"the tracking weights {weights} are not positive: nothing to score")
    control_hz = float(cfg.env.control_hz)
    return ScoreSpec(
        tracking_weights=weights,
        dt_s=1.0 / control_hz if bool(cfg.reward.scale_by_dt) else 1.0,
        env_steps_per_iteration=int(cfg.scale.num_envs) * int(cfg.ppo.num_steps_per_env),
        episode_steps=max(1, int(round(float(cfg.env.episode_s) * control_hz))),
        tail_fraction=tail_fraction,
        fall_penalty=fall_penalty,
    )


def convergence_score(rows: Sequence[IterationStats], spec: ScoreSpec) -> float:
    """Tracking fraction minus a fall penalty, over the last ``tail_fraction`` of ``rows``.

    tracking = mean over the tail of sum(tracking terms) / max_tracking_per_step, in [0, 1]
    (1: every env tracks its command exactly at every step). Dividing by the weights makes
    the score independent of the sampled tracking weights, so the search cannot raise it
    by inflating them. falls = failures per env-step x episode_steps, the falls a
    full-length episode would see, capped at 1. score = tracking - fall_penalty x falls.
    A policy that falls and restarts keeps earning tracking reward while it stands, hence
    the penalty. Empty ``rows``: -fall_penalty (no evidence of convergence).
    """
    if not rows:
        return -spec.fall_penalty
    n_tail = max(1, math.ceil(spec.tail_fraction * len(rows)))
    tail = rows[-n_tail:]
    tracked = sum(sum(r.terms.get(t, 0.0) for t in spec.tracking_weights) for r in tail)
    tracking = tracked / (n_tail * spec.max_tracking_per_step)
    per_env_step = sum(r.failures for r in tail) / (n_tail * spec.env_steps_per_iteration)
    falls = min(1.0, per_env_step * spec.episode_steps)
    return tracking - spec.fall_penalty * falls


def run_iterations(engine: Engine, run_id: int) -> list[IterationStats]:
    """A run's training curve from ``train_iterations`` / ``train_reward_terms``."""
    from lunarexp.db.models import TrainIteration, TrainRewardTerm

    with engine.connect() as conn:
        its = conn.execute(select(TrainIteration.iteration, TrainIteration.extra)
                           .where(TrainIteration.run_id == run_id)
                           .order_by(TrainIteration.iteration)).all()
        terms = conn.execute(select(TrainRewardTerm.iteration, TrainRewardTerm.term,
                                    TrainRewardTerm.value)
                             .where(TrainRewardTerm.run_id == run_id,
                                    TrainRewardTerm.term.in_(TRACKING_TERMS))).all()
    by_it: dict[int, dict[str, float]] = {}
    for it, term, value in terms:
        by_it.setdefault(it, {})[term] = float(value or 0.0)
    return [IterationStats.from_row(by_it.get(it), extra) for it, extra in its]


def eval_summary(engine: Engine, run_id: int) -> dict[str, float]:
    """Evaluation traversals of a run: fraction fallen, mean tracking error."""
    from lunarexp.db.models import Rollout

    with engine.connect() as conn:
        rows = conn.execute(select(Rollout.fell, Rollout.tracking_error)
                            .where(Rollout.run_id == run_id)).all()
    if not rows:
        return {}
    errors = [e for _, e in rows if e is not None]
    out = {"eval_fell_fraction": sum(bool(f) for f, _ in rows) / len(rows)}
    if errors:
        out["eval_tracking_error"] = sum(errors) / len(errors)
    return out


# ----------------------------------------------------------------------------- storage
def open_storage(db_url: str, heartbeat_s: int | None = 60) -> optuna.storages.RDBStorage:
    """Optuna's RDB storage on the results database (see the module docstring)."""
    from lunarexp.db import open_db

    open_db(db_url).dispose()  # lunarexp schema (and SQLite's folder and WAL mode) first
    sqlite = make_url(db_url).get_backend_name() == "sqlite"
    engine_kwargs = ({"connect_args": {"timeout": SQLITE_TIMEOUT_S}} if sqlite
                     else {"pool_pre_ping": True})
    heartbeat = {}
    if heartbeat_s:
        heartbeat = {"heartbeat_interval": int(heartbeat_s), "grace_period": 2 * int(heartbeat_s)}
    with warnings.catch_warnings():  # heartbeats are "experimental" since Optuna 2.8
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        if heartbeat_s:
            heartbeat["heartbeat_stale_trial_callback"] = (
                optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=1))
        storage = optuna.storages.RDBStorage(db_url, engine_kwargs=engine_kwargs, **heartbeat)
    if sqlite:
        _sqlite_write_lock_up_front(storage.engine)
    return storage


def _sqlite_write_lock_up_front(engine: Engine) -> None:
    """Make every transaction of ``engine`` BEGIN IMMEDIATE (SQLAlchemy's pysqlite recipe).

    pysqlite begins deferred: a transaction that reads, then writes, while another process
    writes gets SQLITE_BUSY at once, without waiting for the busy timeout. Optuna's
    transactions are short, so taking the write lock at BEGIN costs nothing.
    """

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection, _record) -> None:
        dbapi_connection.isolation_level = None
        dbapi_connection.execute(f"PRAGMA busy_timeout = {int(SQLITE_TIMEOUT_S * 1000)}")

    @event.listens_for(engine, "begin")
    def _on_begin(conn) -> None:
        conn.exec_driver_sql("BEGIN IMMEDIATE")

    engine.dispose()  # connections opened before the listeners are dropped


# ----------------------------------------------------------------------------- study
def check_settings(settings: TuneSettings) -> SearchSpace:
    """Refuse overrides the tuner owns and bad names; returns the parsed space."""
    if not settings.study or set(settings.study) - _STUDY_NAME_CHARS:
        raise TuneError(f"study name {settings.study!r}: use letters, digits, '_' and '-' only "
                        "(it names the exported preset reward=tuned_<study>)")
    for ov in settings.overrides:
        key = ov.lstrip("+~")
        if key.startswith(_OWNED_GROUPS) or key.startswith("reward.weights."):
            raise TuneError(
                f"override {ov!r}: the tuner sets the reward preset (the space's base), the "
                f"weights, the contact presets (--soft-contact) and db.url (--db) itself")
    return load_space(settings.space)


def run_overrides(settings: TuneSettings, space: SearchSpace, workers: int = 1) -> list[str]:
    """Overrides of every run of the study, before the trial's weights."""
    user_keys = {ov.lstrip("+~").split("=", 1)[0] for ov in settings.overrides}
    threads = max(1, (os.cpu_count() or 1) // max(1, workers))
    defaults = {"runtime.torch_threads": threads, "runtime.sim_threads": threads,
                "runtime.progress": "false"}
    url = settings.db_url.replace("\\", "\\\\").replace("'", "\\'")
    return ([f"reward={space.base}", f"contact={settings.soft_contact}", f"db.url='{url}'"]
            + [f"{k}={v}" for k, v in defaults.items() if k not in user_keys]
            + list(settings.overrides))


def _setup(settings: TuneSettings, space: SearchSpace) -> dict[str, Any]:
    from lunarexp.config import compose, config_hash

    cfg = compose(run_overrides(settings, space))
    return {"config_hash": config_hash(cfg), "space": space.to_dict(), "space_name": space.name,
            "soft_contact": settings.soft_contact, "multi_objective": settings.multi_objective,
            "overrides": list(settings.overrides)}


def _directions(settings: TuneSettings) -> list[str]:
    return ["maximize", "maximize"] if settings.multi_objective else ["maximize"]


def _sampler(settings: TuneSettings, worker: int, n_done: int) -> optuna.samplers.BaseSampler:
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


def _pruner(settings: TuneSettings) -> optuna.pruners.BasePruner:
    if settings.pruner == "none" or settings.multi_objective:
        return optuna.pruners.NopPruner()
    if settings.pruner == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=settings.n_startup_trials,
                                           n_warmup_steps=settings.n_warmup_steps)
    raise TuneError(f"pruner {settings.pruner!r}: use median or none")


def create_or_load(settings: TuneSettings) -> optuna.Study:
    """Create the study, or load it and check it was run with the same setup."""
    space = check_settings(settings)
    setup = _setup(settings, space)
    storage = open_storage(settings.db_url, settings.heartbeat_s)
    study = optuna.create_study(storage=storage, study_name=settings.study,
                                directions=_directions(settings), load_if_exists=True)
    stored = study.user_attrs.get(SETUP_ATTR)
    if stored is None:
        study.set_user_attr(SETUP_ATTR, setup)
        return study
    changed = [k for k in ("config_hash", "space", "soft_contact", "multi_objective")
               if stored.get(k) != setup[k]]
    if changed:
        raise TuneError(f"study {settings.study!r} exists with another {', '.join(changed)} "
                        "(its trials would not compare with new ones); resume it with its "
                        "original options or start a new --study")
    return study


class Objective:
    """One trial: rigid run, soft run by transfer, scores, the min (or both)."""

    def __init__(self, settings: TuneSettings, space: SearchSpace, base_overrides: list[str]):
        from lunarexp.db import open_db

        self.settings = settings
        self.space = space
        self.base_overrides = base_overrides
        self.engine = open_db(settings.db_url)
        self.last_trial_number: int | None = None

    def __call__(self, trial: optuna.Trial) -> float | tuple[float, float]:
        from lunarexp.train.signals import RunInterrupted, StopTraining

        self.last_trial_number = trial.number
        try:
            return self._run(trial)
        except StopTraining as exc:
            raise optuna.TrialPruned(str(exc)) from exc
        except RunInterrupted as exc:
            # Queue the same weights: the next start resumes this trial's runs from their
            # checkpoints instead of losing them.
            trial.set_user_attr("error", f"interrupted: {exc}")
            trial.study.enqueue_trial(trial.params, user_attrs={"retry_of": trial.number})
            raise
        except Exception as exc:
            trial.set_user_attr("error", f"{type(exc).__name__}: {exc}"[:4000])
            raise

    def _run(self, trial: optuna.Trial) -> float | tuple[float, float]:
        from lunarexp.config import compose
        from lunarexp.pipeline import run_experiment, twin_config

        s = self.settings
        weights = self.space.sample(trial)
        trial.set_user_attr("weights", weights)
        soft_cfg = compose(self.base_overrides + weight_overrides(weights))
        # The twin is built exactly as the pipeline builds it, so the soft run finds it done.
        rigid_cfg = twin_config(soft_cfg)
        labels = {"engine": self.engine, "study_name": s.study, "trial_number": trial.number}

        spec = score_spec(rigid_cfg, s.tail_fraction, s.fall_penalty)
        reporter = _Reporter(trial, spec, s, enabled=not s.multi_objective)
        rigid = run_experiment(rigid_cfg, on_iteration=reporter, **labels)
        trial.set_user_attr("run_id_rigid", rigid.id)
        rows = run_iterations(self.engine, rigid.id)
        if reporter.reported == 0:  # served from the database: replay its curve
            for i, row in enumerate(rows, start=1):
                reporter.report(i, rows[:i])
        score_rigid = convergence_score(rows, spec)
        trial.set_user_attr("score_rigid", score_rigid)
        for k, v in eval_summary(self.engine, rigid.id).items():
            trial.set_user_attr(f"{k}_rigid", v)

        soft = run_experiment(soft_cfg, **labels)
        trial.set_user_attr("run_id_soft", soft.id)
        score_soft = convergence_score(run_iterations(self.engine, soft.id),
                                       score_spec(soft_cfg, s.tail_fraction, s.fall_penalty))
        trial.set_user_attr("score_soft", score_soft)
        for k, v in eval_summary(self.engine, soft.id).items():
            trial.set_user_attr(f"{k}_soft", v)
        if s.multi_objective:
            return score_rigid, score_soft
        return min(score_rigid, score_soft)


class _Reporter:
    """``on_iteration`` of the rigid run: reports its running score, stops it if pruned."""

    def __init__(self, trial: optuna.Trial, spec: ScoreSpec, settings: TuneSettings,
                 enabled: bool):
        self.trial = trial
        self.spec = spec
        self.settings = settings
        self.enabled = enabled
        self.rows: list[IterationStats] = []
        self.reported = 0

    def __call__(self, iteration: int, row: dict[str, Any]) -> None:
        self.rows.append(IterationStats.from_row(row.get("terms"), row.get("extra")))
        self.report(iteration, self.rows)

    def report(self, iteration: int, rows: Sequence[IterationStats]) -> None:
        from lunarexp.train.signals import StopTraining

        self.reported += 1
        if not self.enabled:
            return
        value = convergence_score(rows, self.spec)
        self.trial.report(value, iteration)
        if self.trial.should_prune():
            self.trial.set_user_attr("pruned_at_iteration", iteration)
            raise StopTraining(f"pruned by optuna study {self.settings.study} trial "
                               f"{self.trial.number} at iteration {iteration} "
                               f"(running score {value:.3f})")


# ----------------------------------------------------------------------------- workers
def progress_line(study: optuna.Study, trial: FrozenTrial, worker: int | None = None) -> str:
    """One line for a finished trial: number, state, scores, best so far."""
    who = "" if worker is None else f"worker {worker} "
    a = trial.user_attrs
    scores = ", ".join(f"{k.removeprefix('score_')} {a[k]:.3f}" for k in ("score_rigid", "score_soft")
                       if k in a)
    if trial.state == TrialState.COMPLETE:
        values = "/".join(f"{v:.3f}" for v in trial.values)
        what = f"score {values} ({scores})"
    elif trial.state == TrialState.PRUNED:
        what = f"at iteration {a.get('pruned_at_iteration', '?')}"
    else:
        what = a.get("error", "").splitlines()[0] if a.get("error") else ""
    return f"[tune] {who}trial {trial.number} {trial.state.name} {what} | best: {best_line(study)}"


def best_line(study: optuna.Study) -> str:
    try:
        best = best_trial(study)
    except TuneError:
        return "none yet"
    return f"trial {best.number}, worst case {_worst_case(best):.3f}"


def _worst_case(t: FrozenTrial) -> float:
    return min(t.values)


def best_trial(study: optuna.Study) -> FrozenTrial:
    """The best trial; for a Pareto front, the front's trial with the best worst case."""
    front = study.best_trials
    if not front:
        raise TuneError(f"study {study.study_name!r} has no completed trial")
    return max(front, key=_worst_case)


def work(settings: TuneSettings, n_trials: int, *, worker: int = 0, workers: int = 1,
         pruner: optuna.pruners.BasePruner | None = None) -> None:
    """Run ``n_trials`` trials of the (existing) study in this process.

    A trial that raises is recorded FAIL and the next one starts; RunInterrupted (SIGTERM,
    Ctrl-C) and KeyboardInterrupt stop the worker.
    """
    from lunarexp.train.signals import RunInterrupted

    space = load_space(settings.space)
    storage = open_storage(settings.db_url, settings.heartbeat_s)
    n_done = len(optuna.load_study(study_name=settings.study, storage=storage).trials)
    study = optuna.load_study(study_name=settings.study, storage=storage,
                              sampler=_sampler(settings, worker, n_done),
                              pruner=pruner or _pruner(settings))
    objective = Objective(settings, space, run_overrides(settings, space, workers))
    label = worker if workers > 1 else None

    def on_finished(study: optuna.Study, trial: FrozenTrial) -> None:
        print(progress_line(study, trial, label), flush=True)

    for _ in range(n_trials):
        objective.last_trial_number = None
        try:
            study.optimize(objective, n_trials=1, callbacks=[on_finished], gc_after_trial=True)
        except RunInterrupted:
            raise
        except Exception:
            number = objective.last_trial_number
            trial = next((t for t in reversed(study.get_trials(deepcopy=False))
                          if t.number == number), None)
            if trial is None:  # failed before a trial existed (storage): not a trial's fault
                raise
            print(progress_line(study, trial, label), flush=True)


def _worker_main(settings: dict[str, Any], n_trials: int, worker: int, workers: int) -> None:
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # our progress line says it
    work(TuneSettings(**settings), n_trials, worker=worker, workers=workers)


def shares(n_trials: int, workers: int) -> list[int]:
    """``n_trials`` split over ``workers`` as evenly as possible (no zero shares)."""
    workers = max(1, min(workers, n_trials))
    return [n_trials // workers + (k < n_trials % workers) for k in range(workers)]


def run_study(settings: TuneSettings, n_trials: int, workers: int = 1, *,
              pruner: optuna.pruners.BasePruner | None = None) -> optuna.Study:
    """Create or resume the study, then run ``n_trials`` more trials on ``workers``
    processes (1: in this process; more: spawned processes sharing the storage). A
    ``pruner`` object replaces the settings' pruner and runs in this process.

    Raises RuntimeError when a worker process exits with an error.
    """
    study = create_or_load(settings)
    if n_trials <= 0:
        return study
    if workers <= 1 or pruner is not None:
        work(settings, n_trials, pruner=pruner)
        return study
    ctx = multiprocessing.get_context("spawn")
    split = shares(n_trials, workers)
    procs = [ctx.Process(target=_worker_main, args=(asdict(settings), n, k, len(split)),
                         name=f"lunarexp-tune-{k}")
             for k, n in enumerate(split)]
    for p in procs:
        p.start()
    try:
        for p in procs:
            p.join()
    except KeyboardInterrupt:
        for p in procs:
            p.terminate()  # SIGTERM: each worker's runs are marked interrupted
        for p in procs:
            p.join()
        raise
    bad = [(p.name, p.exitcode) for p in procs if p.exitcode != 0]
    if bad:
        raise RuntimeError(f"tune workers exited with errors: {bad}")
    return study


# ----------------------------------------------------------------------------- export
def export_best(db_url: str, study_name: str, conf_dir: Path | None = None) -> Path:
    """Write the best trial's weights as ``conf/reward/tuned_<study>.yaml``.

    The file is a whole reward group (name, weights, smoothing, kernel widths, scale_by_dt)
    taken from the reward group the trials composed (the space's base preset under the
    study's overrides), with the searched weights replaced; compose it with
    ``reward=tuned_<study>``.
    """
    from lunarexp import config

    conf_dir = Path(conf_dir or config.CONF_DIR)
    storage = open_storage(db_url, heartbeat_s=None)
    try:
        study = optuna.load_study(study_name=study_name, storage=storage)
    except KeyError as exc:
        raise TuneError(f"no study {study_name!r} in {_safe_url(db_url)}") from exc
    setup = study.user_attrs.get(SETUP_ATTR)
    if setup is None:
        raise TuneError(f"study {study_name!r} was not created by lunarexp-tune")
    best = best_trial(study)
    space = parse_space(setup["space"], name=setup["space_name"], conf_dir=conf_dir)
    settings = TuneSettings(db_url=db_url, study=study_name, overrides=tuple(setup["overrides"]),
                            soft_contact=setup["soft_contact"])
    cfg = config.compose(run_overrides(settings, space))
    reward = config.to_container(cfg)["reward"]
    reward["name"] = f"tuned_{study_name}"
    reward["weights"] = {**reward["weights"], **space.weights(best.params)}

    a = best.user_attrs
    header = (
        f"# Reward weights tuned by lunarexp-tune: study {study_name!r}, trial {best.number}\n"
        f"# (score_rigid {a.get('score_rigid', float('nan')):.4f}, "
        f"score_soft {a.get('score_soft', float('nan')):.4f}; "
        f"runs {a.get('run_id_rigid')} and {a.get('run_id_soft')} in {_safe_url(db_url)}),\n"
        f"# searched over conf/tune/{space.name}.yaml around reward={space.base}; "
        f"written {time.strftime('%Y-%m-%d %H:%M')}.\n"
        f"# Use: lunarexp reward=tuned_{study_name}\n")
    path = conf_dir / "reward" / f"tuned_{study_name}.yaml"
    path.write_text(header + yaml.safe_dump(reward, sort_keys=False))
    return path


def _safe_url(url: str) -> str:
    return make_url(url).render_as_string(hide_password=True)


__all__ = [
    "IterationStats", "Objective", "ScoreSpec", "TuneError", "TuneSettings", "best_trial",
    "convergence_score", "create_or_load", "eval_summary", "export_best", "open_storage",
    "progress_line", "run_iterations", "run_study", "score_spec", "shares", "work",
]
