"""Reward-weight search with Optuna: weights that converge under rigid *and* granular contact.

``lunarexp-tune`` runs a study; its parts, one job each:

- :mod:`lunarexp.tune.space`: the search space (``tune/<space>.yaml``);
- :mod:`lunarexp.tune.settings`: what a study runs (:class:`TuneSettings`);
- :mod:`lunarexp.tune.score`: a run's convergence score from its training curve;
- :mod:`lunarexp.tune.storage`: the study's Optuna storage, in the results database;
- :mod:`lunarexp.tune.study`: creating or resuming a study, its sampler, pruner and best trial;
- :mod:`lunarexp.tune.objective`: one trial (a rigid run, the soft run by transfer, the
  min of their scores);
- :mod:`lunarexp.tune.workers`: worker processes running the trials;
- :mod:`lunarexp.tune.export`: the best weights as the reward preset ``tuned_<study>``.
"""

from lunarexp.tune.export import export_best
from lunarexp.tune.objective import Objective
from lunarexp.tune.score import (
    IterationStats,
    ScoreSpec,
    convergence_score,
    eval_summary,
    run_iterations,
    score_spec,
)
from lunarexp.tune.settings import TuneError, TuneSettings
from lunarexp.tune.space import SearchSpace, SpaceError, WeightRange, load_space
from lunarexp.tune.storage import open_storage
from lunarexp.tune.study import best_trial, create_or_load
from lunarexp.tune.workers import progress_line, run_study, shares, work

__all__ = [
    "IterationStats",
    "Objective",
    "ScoreSpec",
    "SearchSpace",
    "SpaceError",
    "TuneError",
    "TuneSettings",
    "WeightRange",
    "best_trial",
    "convergence_score",
    "create_or_load",
    "eval_summary",
    "export_best",
    "load_space",
    "open_storage",
    "progress_line",
    "run_iterations",
    "run_study",
    "score_spec",
    "shares",
    "work",
]
