"""The convergence score and the search space, without training."""

from __future__ import annotations

import math

import pytest
import yaml

from lunarexp.config import CONF_DIR, compose
from lunarexp.tune.score import IterationStats, ScoreSpec, convergence_score, score_spec
from lunarexp.tune.space import SpaceError, load_space, parse_space, weight_overrides

SPEC = ScoreSpec(
    tracking_weights={"track_lin_vel": 1.0, "track_yaw_rate": 0.5},
    dt_s=0.02,
    env_steps_per_iteration=64,
    episode_steps=100,
    tail_fraction=0.2,
    fall_penalty=0.5,
)


def _row(lin, yaw, failures=0.0):
    return IterationStats(
        terms={"track_lin_vel": lin, "track_yaw_rate": yaw, "action_rate": -5.0}, failures=failures
    )


def test_score_averages_the_last_fifth_and_charges_falls_per_episode():
    # 10 iterations -> tail of ceil(0.2 x 10) = 2. Early rows must not count.
    rows = [_row(0.0, 0.0, failures=50.0)] * 8 + [_row(0.015, 0.006), _row(0.018, 0.009, 1.0)]
    # tracking = (0.021 + 0.027) / (2 x (1.0 + 0.5) x 0.02) = 0.048 / 0.06 = 0.8
    # falls = 1 failure / (2 x 64 env-steps) x 100 steps per episode = 0.78125
    # score = 0.8 - 0.5 x 0.78125 = 0.409375
    assert convergence_score(rows, SPEC) == pytest.approx(0.409375)


def test_score_is_one_for_exact_tracking_without_falls():
    # Tracking kernels exp(-|e|^2 / sigma^2) are 1 at zero error: weighted value = w x dt.
    perfect = _row(1.0 * 0.02, 0.5 * 0.02)
    assert convergence_score([perfect] * 5, SPEC) == pytest.approx(1.0)


def test_fall_penalty_is_capped_at_one_fall_per_episode():
    rows = [_row(0.03, 0.0, failures=1e6)]
    # tracking = 0.03 / 0.03 = 1; falls capped at 1 -> 1 - 0.5
    assert convergence_score(rows, SPEC) == pytest.approx(0.5)


def test_score_of_no_iterations_is_the_full_penalty():
    assert convergence_score([], SPEC) == -0.5


def test_score_spec_of_the_smoke_config():
    spec = score_spec(compose([]))
    # conf/reward/report.yaml: tracking weights 1.0 and 0.5; env.control_hz 50 -> dt 0.02;
    # scale/smoke: 8 envs x 8 steps; env.episode_s 20 s x 50 Hz = 1000 steps.
    assert dict(spec.tracking_weights) == {"track_lin_vel": 1.0, "track_yaw_rate": 0.5}
    assert spec.dt_s == pytest.approx(0.02)
    assert spec.env_steps_per_iteration == 64
    assert spec.episode_steps == 1000
    assert spec.max_tracking_per_step == pytest.approx(0.03)


def test_report_space_brackets_the_report_weights_with_their_signs():
    space = load_space("report")
    report = yaml.safe_load((CONF_DIR / "reward" / "report.yaml").read_text())["weights"]
    assert space.base == "report"
    assert {r.term for r in space.ranges} <= set(report)
    for r in space.ranges:
        assert r.param == f"reward.{r.term}"
        assert r.sign == math.copysign(1, report[r.term])
        assert r.low < abs(report[r.term]) < r.high


def test_space_rejects_an_unknown_term():
    with pytest.raises(SpaceError, match="terms.track_lin_velocity: unknown reward term"):
        parse_space(
            {"base": "report", "terms": {"track_lin_velocity": {"sign": 1, "low": 0.1, "high": 1}}},
            name="bad",
        )


def test_space_rejects_a_sign_against_the_base_preset():
    with pytest.raises(SpaceError, match="action_rate.sign = 1: the base preset"):
        parse_space({"terms": {"action_rate": {"sign": 1, "low": 0.01, "high": 1}}}, name="bad")


def test_space_rejects_an_empty_or_inverted_range():
    with pytest.raises(SpaceError, match="need 0 < low < high"):
        parse_space({"terms": {"action_rate": {"sign": -1, "low": 1.0, "high": 0.1}}}, name="bad")


def test_weight_overrides_compose_to_the_exact_values():
    weights = {"action_rate": -0.012345678901234567, "joint_torque": -3.3e-06}
    cfg = compose(weight_overrides(weights))
    assert cfg.reward.weights.action_rate == weights["action_rate"]
    assert cfg.reward.weights.joint_torque == weights["joint_torque"]


def _engine_with_rollouts(tmp_path, traversals):
    """A database with one run and its traversals (scenario, net tracking error, fell)."""
    from sqlalchemy.orm import Session

    from lunarexp.db import open_db
    from lunarexp.db.models import Rollout, Run

    engine = open_db(f"sqlite:///{tmp_path / 'score.db'}")
    with Session(engine) as session:
        run = Run(config_hash="h" * 64, contact="rigid", seed=0, status="completed", config={})
        session.add(run)
        session.flush()
        for i, (scenario, err, fell) in enumerate(traversals):
            session.add(
                Rollout(
                    run_id=run.id,
                    scenario=scenario,
                    traversal_index=i,
                    net_tracking_error=err,
                    fell=fell,
                )
            )
        session.commit()
        return engine, run.id


def test_evaluation_score_averages_scenarios_alike_and_charges_falls(tmp_path):
    from lunarexp.tune.score import evaluation_score

    # slow: errors 0.1 and 0.3 (mean 0.2); fast: one traversal, error 2.0 capped at 1, fell.
    # tracking = (0.2 + 1.0) / 2 = 0.6; fell = 1 / 3; score = 1 - 0.6 - 0.5 / 3.
    engine, run_id = _engine_with_rollouts(
        tmp_path, [("slow", 0.1, False), ("slow", 0.3, False), ("fast", 2.0, True)]
    )
    assert evaluation_score(engine, run_id, fall_penalty=0.5, step_penalty=0.0) == pytest.approx(
        0.4 - 0.5 / 3
    )
    assert evaluation_score(engine, run_id, fall_penalty=0.0, step_penalty=0.0) == pytest.approx(
        0.4
    )
    # No foot samples stored: no traversal is known to step, each is charged.
    assert evaluation_score(engine, run_id, fall_penalty=0.0, step_penalty=0.5) == pytest.approx(
        0.4 - 0.5
    )


def test_eval_summary_holds_the_net_tracking_error_the_objective_charges(tmp_path):
    from lunarexp.tune.score import eval_summary

    # net errors 0.1, 0.3 and none (a traversal without one is left out): mean 0.2;
    # no gross error stored, so no gross key; one of three fell.
    engine, run_id = _engine_with_rollouts(
        tmp_path, [("slow", 0.1, False), ("slow", 0.3, True), ("fast", None, False)]
    )
    summary = eval_summary(engine, run_id)
    assert summary == pytest.approx({"eval_fell_fraction": 1 / 3, "eval_net_tracking_error": 0.2})


def test_evaluation_score_charges_the_traversals_that_shuffle(tmp_path, monkeypatch):
    import lunarexp.report.tables.gait as gait
    from lunarexp.tune.score import evaluation_score

    engine, run_id = _engine_with_rollouts(
        tmp_path,
        [("slow", 0.0, False), ("slow", 0.0, False), ("fast", 0.0, False), ("fast", 0.0, False)],
    )
    # Two step (a trot 3 cm clear), one drags its feet 1 cm deep, one stands in stance.
    summaries = iter(
        [
            {"duty_factor": 0.5, "swing_clearance_m": 0.03},
            {"duty_factor": 0.6, "swing_clearance_m": 0.012},
            {"duty_factor": 0.6, "swing_clearance_m": -0.01},
            {"duty_factor": 0.9, "swing_clearance_m": 0.02},
        ]
    )
    monkeypatch.setattr(gait, "rollout_gait", lambda feet, dt_s: next(summaries))
    with engine.begin() as conn:
        conn.exec_driver_sql("UPDATE rollouts SET dt_s = 0.02")
    # tracking exact, no falls, half the traversals shuffle: 1 - 0.5 x 0.5.
    assert evaluation_score(engine, run_id, step_penalty=0.5) == pytest.approx(0.75)


@pytest.mark.parametrize(
    "summary, stepping",
    [
        ({"duty_factor": 0.5, "swing_clearance_m": 0.03}, True),
        ({"duty_factor": 0.75, "swing_clearance_m": 0.01}, True),  # both bounds included
        ({"duty_factor": 0.76, "swing_clearance_m": 0.05}, False),
        ({"duty_factor": 0.5, "swing_clearance_m": 0.009}, False),
        ({"duty_factor": float("nan"), "swing_clearance_m": 0.03}, False),
        (None, False),
    ],
)
def test_a_traversal_steps_with_duty_at_most_075_and_feet_1_cm_clear(summary, stepping):
    from lunarexp.tune.score import steps

    assert steps(summary) is stepping


def test_evaluation_score_of_a_run_without_traversals_is_refused(tmp_path):
    from lunarexp.tune.score import evaluation_score
    from lunarexp.tune.settings import TuneError

    engine, run_id = _engine_with_rollouts(tmp_path, [])
    with pytest.raises(TuneError, match="eval_traversals > 0"):
        evaluation_score(engine, run_id)
