"""The evaluation registry: cached, redone after a kill, failures leave no rollouts,
racing evaluators of one evaluation, the pipeline's home evaluation."""

from __future__ import annotations

import hashlib
import threading
from datetime import timedelta

import pytest
from sqlalchemy import func, select, update

from lunarexp.db import Evaluation, LostClaimError, Rollout, RunRegistry, store_rollout
from lunarexp.db.evaluations import EvaluationRegistry, home_rollout
from lunarexp.db.models import JointSample, utc_now

from db_workers import joint_arrays

RUN_HASH = hashlib.sha256(b"run").hexdigest()
EVAL_HASH = hashlib.sha256(b"soft evaluation").hexdigest()
EVAL_CONFIG = {"contact": {"name": "soft"}}


@pytest.fixture
def run_id(engine, tmp_path):
    registry = RunRegistry(engine)
    run = registry.resolve(
        RUN_HASH, {"contact": {"name": "rigid"}}, "rigid", 0, False, tmp_path / "artifacts"
    ).record
    registry.complete(run.id)
    return run.id


def resolve(registry, run_id, force=False):
    return registry.resolve(run_id, EVAL_HASH, EVAL_CONFIG, "soft", ["contact=soft"], force=force)


def write_rollouts(engine, run_id, evaluation_id, n=2):
    for i in range(n):
        store_rollout(
            engine,
            {"run_id": run_id, "evaluation_id": evaluation_id, "scenario": "slow", "index": i},
            joint_arrays(5),
        )


def count(engine, table, *where):
    with engine.connect() as conn:
        return conn.execute(select(func.count()).select_from(table).where(*where)).scalar_one()


def test_completed_evaluation_is_served_from_the_database(engine, run_id):
    registry = EvaluationRegistry(engine)
    first = resolve(registry, run_id)
    assert first.action == "new" and first.record.status == "running"
    assert first.record.overrides == ["contact=soft"] and not first.record.home
    write_rollouts(engine, run_id, first.record.id)
    registry.complete(first.record.id)
    again = resolve(registry, run_id)
    assert again.action == "cached" and again.record.id == first.record.id
    assert count(engine, Rollout) == 2


def test_forced_evaluation_starts_over_without_the_old_rollouts(engine, run_id):
    registry = EvaluationRegistry(engine)
    evaluation_id = resolve(registry, run_id).record.id
    write_rollouts(engine, run_id, evaluation_id)
    registry.complete(evaluation_id)
    forced = resolve(registry, run_id, force=True)
    assert (forced.action, forced.record.id) == ("new", evaluation_id)
    assert count(engine, Rollout) == 0 and count(engine, JointSample) == 0


@pytest.mark.parametrize("end", ["fail", "interrupt"])
def test_an_evaluation_that_ends_early_keeps_no_rollouts(engine, run_id, end):
    registry = EvaluationRegistry(engine)
    evaluation_id = resolve(registry, run_id).record.id
    write_rollouts(engine, run_id, evaluation_id)
    getattr(registry, end)(evaluation_id, "stopped half-way")
    got = registry.get(evaluation_id)
    assert got.status == {"fail": "failed", "interrupt": "interrupted"}[end]
    assert count(engine, Rollout) == 0 and count(engine, JointSample) == 0
    assert resolve(registry, run_id).action == "resume"


def test_a_killed_evaluators_partial_rollouts_are_deleted_when_it_is_redone(engine, run_id):
    # Killed (SIGKILL): nothing marked it failed; its owner's heartbeat goes stale.
    dead = EvaluationRegistry(engine, host="node-3.cluster", pid=4242)
    evaluation_id = resolve(dead, run_id).record.id
    write_rollouts(engine, run_id, evaluation_id)
    with engine.begin() as conn:
        conn.execute(
            update(Evaluation)
            .where(Evaluation.id == evaluation_id)
            .values(heartbeat_at=utc_now() - timedelta(seconds=600))
        )
    registry = EvaluationRegistry(engine, stale_after_s=120)
    redo = resolve(registry, run_id)
    assert (redo.action, redo.record.id) == ("resume", evaluation_id)
    assert "heartbeat of process 4242 on host node-3.cluster" in redo.reason
    assert count(engine, Rollout) == 0, "the partial rollouts of the killed attempt"
    with pytest.raises(LostClaimError):
        dead.complete(evaluation_id)


def test_racing_evaluators_evaluate_once_and_the_other_is_served(engine, run_id):
    barrier = threading.Barrier(2)
    loser_resolved = threading.Event()
    outcome: dict[str, object] = {}

    def evaluator(host: str) -> None:
        registry = EvaluationRegistry(engine, host=host, pid=1000)
        barrier.wait()
        res = resolve(registry, run_id)
        outcome[host] = res.action
        if res.action == "new":
            # The winner holds its claim until the other has resolved: otherwise a quick
            # winner completes first and the other is (rightly) served "cached", and the
            # race this test is about never happens.
            assert loser_resolved.wait(timeout=60)
            write_rollouts(engine, run_id, res.record.id, n=3)
            registry.complete(res.record.id)
            return
        loser_resolved.set()
        assert registry.wait_for(res.record.id, poll_s=0.02, timeout_s=60) == "completed"
        outcome[host + " then"] = resolve(registry, run_id).action

    threads = [threading.Thread(target=evaluator, args=(h,)) for h in ("node-a", "node-b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert sorted(outcome[h] for h in ("node-a", "node-b")) == ["new", "wait"]
    waiter = next(h for h in ("node-a", "node-b") if outcome[h] == "wait")
    assert outcome[waiter + " then"] == "cached"
    assert count(engine, Evaluation) == 1 and count(engine, Rollout) == 3


def test_home_evaluation_is_claimed_by_the_runs_owner_whatever_its_state(engine, run_id):
    registry = EvaluationRegistry(engine)
    home = registry.claim_home(run_id, RUN_HASH, {"contact": {"name": "rigid"}}, "rigid")
    assert home.home and home.status == "running" and home.overrides == []
    write_rollouts(engine, run_id, home.id)
    again = registry.claim_home(run_id, RUN_HASH, {"contact": {"name": "rigid"}}, "rigid")
    assert again.id == home.id and count(engine, Rollout) == 0, "a resume evaluates afresh"
    write_rollouts(engine, run_id, home.id)
    registry.complete(home.id)
    soft = resolve(registry, run_id).record.id
    write_rollouts(engine, run_id, soft, n=1)
    with engine.connect() as conn:
        homes = conn.execute(select(Rollout.evaluation_id).where(home_rollout())).scalars().all()
    assert homes == [home.id, home.id], "the soft evaluation's rollout is not a home one"
