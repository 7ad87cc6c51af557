"""Reward-weight search with Optuna over rigid and granular contact (``lunarexp-tune``).

:mod:`lunarexp.tune.space` reads the search space; :mod:`lunarexp.tune.study` runs the
trials, scores them and exports the best weights as a reward preset.
"""

from lunarexp.tune.space import SearchSpace, SpaceError, WeightRange, load_space
from lunarexp.tune.study import (
    TuneError,
    TuneSettings,
    convergence_score,
    export_best,
    run_study,
)

__all__ = [
    "SearchSpace",
    "SpaceError",
    "TuneError",
    "TuneSettings",
    "WeightRange",
    "convergence_score",
    "export_best",
    "load_space",
    "run_study",
]
