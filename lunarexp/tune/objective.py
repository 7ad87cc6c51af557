"""One trial: a rigid run, the soft run by transfer, their scores, and the objective.

A trial samples the weights of the search space (:mod:`lunarexp.tune.space`), trains the
rigid run, then the soft run from the rigid run's checkpoint (the pipeline's transfer),
and scores each by how well it tracks its commands without falling: over the tail of its
training curve (:func:`lunarexp.tune.score.convergence_score`, objective ``training``) or
over its evaluation traversals (:func:`lunarexp.tune.score.evaluation_score`,
``evaluation``). The objective is
``min(score_rigid, score_soft)``: a max-min objective rejects a set that converges for
one contact model only, the report's failure mode (rigid-tuned weights failing on soil),
which a mean would let through whenever the other model scores high enough.
``multi_objective`` instead keeps both scores and lets Optuna build the Pareto front;
export then picks the front's best worst case.

A trial whose training raises is FAIL with user attr ``error``; an interrupted one
(SIGTERM, Ctrl-C) queues its weights again, so that the next start resumes its runs from
their checkpoints.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import optuna

from lunarexp.config import compose
from lunarexp.db import open_db
from lunarexp.signals import RunInterrupted, StopTraining
from lunarexp.tune.score import (
    IterationStats,
    ScoreSpec,
    convergence_score,
    eval_summary,
    evaluation_score,
    run_iterations,
    score_spec,
)
from lunarexp.tune.settings import TuneSettings
from lunarexp.tune.space import SearchSpace, weight_overrides


class Objective:
    """One trial: rigid run, soft run by transfer, scores, the min (or both)."""

    def __init__(self, settings: TuneSettings, space: SearchSpace, base_overrides: list[str]):
        self.settings = settings
        self.space = space
        self.base_overrides = base_overrides
        self.engine = open_db(settings.db_url)
        self.last_trial_number: int | None = None

    def __call__(self, trial: optuna.Trial) -> float | tuple[float, float]:
        self.last_trial_number = trial.number
        try:
            return self._run(trial)
        except StopTraining as exc:
            raise optuna.TrialPruned(str(exc)) from exc
        except RunInterrupted as exc:
            # Queue the same weights: the next start resumes this trial's runs from their
            # checkpoints instead of losing them.
            trial.set_user_attr("error", str(exc))
            trial.study.enqueue_trial(trial.params, user_attrs={"retry_of": trial.number})
            raise
        except Exception as exc:
            trial.set_user_attr("error", f"{type(exc).__name__}: {exc}"[:4000])
            raise

    def _run(self, trial: optuna.Trial) -> float | tuple[float, float]:
        # Here, not at the top: the pipeline loads torch and MuJoCo (seconds), which
        # lunarexp-tune's start, --help and --export do not need.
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
            for i in range(1, len(rows) + 1):
                reporter.report(i, rows[:i])
        score_rigid = (
            evaluation_score(self.engine, rigid.id, s.fall_penalty, s.step_penalty)
            if s.objective == "evaluation"
            else convergence_score(rows, spec)
        )
        trial.set_user_attr("score_rigid", score_rigid)
        for k, v in eval_summary(self.engine, rigid.id).items():
            trial.set_user_attr(f"{k}_rigid", v)

        soft = run_experiment(soft_cfg, **labels)
        trial.set_user_attr("run_id_soft", soft.id)
        score_soft = (
            evaluation_score(self.engine, soft.id, s.fall_penalty, s.step_penalty)
            if s.objective == "evaluation"
            else convergence_score(
                run_iterations(self.engine, soft.id),
                score_spec(soft_cfg, s.tail_fraction, s.fall_penalty),
            )
        )
        trial.set_user_attr("score_soft", score_soft)
        for k, v in eval_summary(self.engine, soft.id).items():
            trial.set_user_attr(f"{k}_soft", v)
        if s.multi_objective:
            return score_rigid, score_soft
        return min(score_rigid, score_soft)


class _Reporter:
    """``on_iteration`` of the rigid run: reports its running score, stops it if pruned."""

    def __init__(self, trial: optuna.Trial, spec: ScoreSpec, settings: TuneSettings, enabled: bool):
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
        self.reported += 1
        if not self.enabled:
            return
        value = convergence_score(rows, self.spec)
        self.trial.report(value, iteration)
        if self.trial.should_prune():
            self.trial.set_user_attr("pruned_at_iteration", iteration)
            raise StopTraining(
                f"pruned by optuna study {self.settings.study} trial "
                f"{self.trial.number} at iteration {iteration} "
                f"(running score {value:.3f})"
            )
