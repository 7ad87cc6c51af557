"""A run's convergence score, from the training curve the database holds.

:func:`convergence_score` turns the last iterations of a run into one number: how well
it tracked its commands, less a penalty for falling. :func:`run_iterations` and
:func:`eval_summary` read what it needs from the results database.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Engine, select

from lunarexp.db.evaluations import home_rollout
from lunarexp.db.models import Rollout, TrainIteration, TrainRewardTerm
from lunarexp.tune.settings import TuneError

TRACKING_TERMS = ("track_lin_vel", "track_yaw_rate")
"""Reward terms whose weighted per-step value, over its maximum, is the tracking score."""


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
        failures = float(extra.get("terminations", 0.0)) + float(
            extra.get("divergence_resets", 0.0)
        )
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
    with engine.connect() as conn:
        its = conn.execute(
            select(TrainIteration.iteration, TrainIteration.extra)
            .where(TrainIteration.run_id == run_id)
            .order_by(TrainIteration.iteration)
        ).all()
        terms = conn.execute(
            select(TrainRewardTerm.iteration, TrainRewardTerm.term, TrainRewardTerm.value).where(
                TrainRewardTerm.run_id == run_id, TrainRewardTerm.term.in_(TRACKING_TERMS)
            )
        ).all()
    by_it: dict[int, dict[str, float]] = {}
    for it, term, value in terms:
        by_it.setdefault(it, {})[term] = float(value or 0.0)
    return [IterationStats.from_row(by_it.get(it), extra) for it, extra in its]


STEP_DUTY_MAX = 0.75
"""Largest duty factor of a traversal that steps (the walking goals' bound)."""
STEP_CLEARANCE_MIN_M = 0.01
"""Least mean swing clearance above the surface, m, of a traversal that steps: the feet
leave the soil (the walking goals' soil bound, applied to both grounds alike)."""


def steps(gait: Mapping[str, Any] | None) -> bool:
    """Whether a traversal's gait summary (:func:`lunarexp.report.tables.gait.rollout_gait`)
    is a stepping gait: duty factor <= :data:`STEP_DUTY_MAX` and mean swing clearance >=
    :data:`STEP_CLEARANCE_MIN_M`; no summary (no foot samples) is not one."""
    if not gait:
        return False
    duty, clearance = gait.get("duty_factor"), gait.get("swing_clearance_m")
    return (
        duty is not None
        and clearance is not None
        and math.isfinite(duty)
        and math.isfinite(clearance)
        and duty <= STEP_DUTY_MAX
        and clearance >= STEP_CLEARANCE_MIN_M
    )


def evaluation_score(
    engine: Engine, run_id: int, fall_penalty: float = 0.5, step_penalty: float = 0.5
) -> float:
    """1 - tracking - fall_penalty x fell - step_penalty x shuffled, over the run's home
    evaluation traversals.

    tracking: per scenario, the mean of min(1, net tracking error) (a traversal without
    one, e.g. a standing command, counts 1), then the mean over scenarios, so each
    scenario weighs alike whatever its traversal count; fell: the fraction of traversals
    that fell; shuffled: the fraction that did not step (:func:`steps`: a policy can track
    by dragging its feet through the soil, which the walking goals count as failing). 1 is
    a policy that steps every traversal exactly and never falls; one that stands still
    scores about 0. Raises TuneError for a run with no evaluation traversal.
    """
    # Here: the report's gait analysis is not needed by the training objective.
    from lunarexp.report.queries import foot_series
    from lunarexp.report.tables.gait import rollout_gait

    with engine.connect() as conn:
        rows = conn.execute(
            select(
                Rollout.id, Rollout.scenario, Rollout.net_tracking_error, Rollout.fell, Rollout.dt_s
            ).where(Rollout.run_id == run_id, home_rollout())
        ).all()
        if not rows:
            raise TuneError(
                f"run {run_id} has no evaluation traversals: the 'evaluation' "
                "objective needs scale.eval_traversals > 0"
            )
        stepped = [
            step_penalty > 0
            and dt_s is not None
            and steps(rollout_gait(foot_series(conn, rid), float(dt_s)))
            for rid, _, _, _, dt_s in rows
        ]
    by_scenario: dict[str, list[float]] = {}
    for _, scenario, err, _, _ in rows:
        by_scenario.setdefault(scenario, []).append(1.0 if err is None else min(1.0, err))
    tracking = sum(sum(v) / len(v) for v in by_scenario.values()) / len(by_scenario)
    fell = sum(bool(r[3]) for r in rows) / len(rows)
    shuffled = 0.0 if step_penalty == 0 else 1.0 - sum(stepped) / len(rows)
    return 1.0 - tracking - fall_penalty * fell - step_penalty * shuffled


def eval_summary(engine: Engine, run_id: int) -> dict[str, float]:
    """Evaluation traversals of a run: fraction fallen, mean gross and net tracking error
    (traversals without one left out; studies before the net one lack that key)."""
    with engine.connect() as conn:
        rows = conn.execute(
            select(Rollout.fell, Rollout.tracking_error, Rollout.net_tracking_error).where(
                Rollout.run_id == run_id, home_rollout()
            )
        ).all()
    if not rows:
        return {}
    out = {"eval_fell_fraction": sum(bool(r[0]) for r in rows) / len(rows)}
    for key, col in (("eval_tracking_error", 1), ("eval_net_tracking_error", 2)):
        values = [r[col] for r in rows if r[col] is not None]
        if values:
            out[key] = sum(values) / len(values)
    return out
