"""What a study runs (:class:`TuneSettings`) and the error of a study run or exported badly."""

from __future__ import annotations

from dataclasses import dataclass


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
    """Search space name (``tune/<space>.yaml``) or path."""
    soft_contact: str = "soft"
    """Contact preset of the soft run; the rigid run is its twin (``contact=rigid``)."""
    objective: str = "training"
    """What scores a run: ``training`` (:func:`~lunarexp.tune.score.convergence_score`,
    its training curve's tail) or ``evaluation`` (:func:`~lunarexp.tune.score.
    evaluation_score`, its evaluation traversals, the report's protocol)."""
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
    step_penalty: float = 0.5
    """Objective ``evaluation``: score lost per traversal share that does not step
    (:func:`lunarexp.tune.score.steps`); 0 scores tracking and falls only."""
    sampler_seed: int | None = None
    """TPE seed, mixed with the worker index and the study's trial count; None: random."""
    enqueue_trials_of: str | None = None
    """Queue the completed trials' weights of this other study (same database and runs),
    to score them under this study's objective without training them again."""
    enqueue_base: bool = False
    """Queue the composed config's own weights (the space's base under the overrides) as
    a trial before any sampled one, once per study, so the study measures its start."""
