"""Worker processes: each runs its share of a study's trials against the shared storage.

:func:`run_study` creates or resumes the study, then runs its trials in this process or
in spawned worker processes (:func:`work`), each printing a progress line per trial.
Each running trial beats a heartbeat; a trial whose worker died (SIGKILL, lost host) is
marked FAIL when any worker next starts a trial, and re-queued once with the same
weights, whose runs then resume from their checkpoints. A trial that raises is FAIL and
the worker goes on; SIGTERM / Ctrl-C stops the worker: the trial is FAIL, its runs are
marked interrupted, and its weights are queued so that the next start resumes those runs.
SIGTERM or Ctrl-C to the parent of spawned workers stops them all the same way.
"""

from __future__ import annotations

import multiprocessing
from dataclasses import asdict
from typing import Any

import optuna
from optuna.trial import FrozenTrial, TrialState

from lunarexp.signals import stop_signals_raise
from lunarexp.tune.objective import Objective
from lunarexp.tune.settings import TuneError, TuneSettings
from lunarexp.tune.space import load_space
from lunarexp.tune.storage import open_storage
from lunarexp.tune.study import (
    best_trial,
    create_or_load,
    enqueue_base,
    enqueue_trials_of,
    make_pruner,
    make_sampler,
    run_overrides,
    worst_case,
)


def progress_line(study: optuna.Study, trial: FrozenTrial, worker: int | None = None) -> str:
    """One line for a finished trial: number, state, scores, best so far."""
    who = "" if worker is None else f"worker {worker} "
    a = trial.user_attrs
    scores = ", ".join(
        f"{k.removeprefix('score_')} {a[k]:.3f}" for k in ("score_rigid", "score_soft") if k in a
    )
    if trial.state == TrialState.COMPLETE:
        values = "/".join(f"{v:.3f}" for v in trial.values)
        what = f"score {values} ({scores})"
    elif trial.state == TrialState.PRUNED:
        what = f"at iteration {a.get('pruned_at_iteration', '?')}"
    else:
        what = a.get("error", "").splitlines()[0] if a.get("error") else ""
    return f"[tune] {who}trial {trial.number} {trial.state.name} {what} | best: {best_line(study)}"


def best_line(study: optuna.Study) -> str:
    """The best trial so far and its worst-case score, or ``none yet``."""
    try:
        best = best_trial(study)
    except TuneError:
        return "none yet"
    return f"trial {best.number}, worst case {worst_case(best):.3f}"


def work(
    settings: TuneSettings,
    n_trials: int,
    *,
    worker: int = 0,
    workers: int = 1,
    pruner: optuna.pruners.BasePruner | None = None,
) -> None:
    """Run ``n_trials`` trials of the (existing) study in this process.

    A trial that raises is recorded FAIL and the next one starts; RunInterrupted (SIGTERM,
    Ctrl-C) and KeyboardInterrupt stop the worker.
    """
    space = load_space(settings.space)
    storage = open_storage(settings.db_url, settings.heartbeat_s)
    n_done = len(optuna.load_study(study_name=settings.study, storage=storage).trials)
    study = optuna.load_study(
        study_name=settings.study,
        storage=storage,
        sampler=make_sampler(settings, worker, n_done),
        pruner=pruner or make_pruner(settings),
    )
    objective = Objective(settings, space, run_overrides(settings, space, workers))
    label = worker if workers > 1 else None

    def on_finished(study: optuna.Study, trial: FrozenTrial) -> None:
        print(progress_line(study, trial, label), flush=True)

    for _ in range(n_trials):
        objective.last_trial_number = None
        try:
            study.optimize(objective, n_trials=1, callbacks=[on_finished], gc_after_trial=True)
        except Exception:  # not RunInterrupted (a KeyboardInterrupt): that stops the worker
            number = objective.last_trial_number
            trial = next(
                (t for t in reversed(study.get_trials(deepcopy=False)) if t.number == number), None
            )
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


def run_study(
    settings: TuneSettings,
    n_trials: int,
    workers: int = 1,
    *,
    pruner: optuna.pruners.BasePruner | None = None,
) -> optuna.Study:
    """Create or resume the study, then run ``n_trials`` more trials on ``workers``
    processes (1: in this process; more: spawned processes sharing the storage). A
    ``pruner`` object replaces the settings' pruner and runs in this process.

    Raises RuntimeError when a worker process exits with an error.
    """
    study = create_or_load(settings)
    if settings.enqueue_base:
        enqueue_base(study, settings, load_space(settings.space))
    if settings.enqueue_trials_of:
        enqueue_trials_of(study, settings, settings.enqueue_trials_of)
    if n_trials <= 0:
        return study
    if workers <= 1 or pruner is not None:
        work(settings, n_trials, pruner=pruner)
        return study
    ctx = multiprocessing.get_context("spawn")
    split = shares(n_trials, workers)
    procs = [
        ctx.Process(
            target=_worker_main,
            args=(asdict(settings), n, k, len(split)),
            name=f"lunarexp-tune-{k}",
        )
        for k, n in enumerate(split)
    ]
    for p in procs:
        p.start()
    try:
        with stop_signals_raise():  # SIGTERM to this parent stops the workers as Ctrl-C does
            for p in procs:
                p.join()
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM as RunInterrupted
        for p in procs:
            p.terminate()  # SIGTERM: each worker's runs are marked interrupted
        for p in procs:
            p.join()
        raise
    bad = [(p.name, p.exitcode) for p in procs if p.exitcode != 0]
    if bad:
        raise RuntimeError(f"tune workers exited with errors: {bad}")
    return study
