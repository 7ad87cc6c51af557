"""The run registry: cache, rerun, resume, dead owners, racing claims."""

from __future__ import annotations

import contextlib
import hashlib
import os
import signal
import socket
import time
from datetime import timedelta

import pytest
import torch
from sqlalchemy import func, select, update

from lunarexp.db import (
    Heartbeat,
    LostClaimError,
    Rollout,
    Run,
    RunRegistry,
    TrainIteration,
    store_rollout,
    write_iteration,
)
from lunarexp.db.models import JointSample, utc_now
from lunarexp.signals import RunInterrupted

from db_procs import read_message, start
from db_workers import joint_arrays

CONFIG = {"contact": "rigid", "ppo": {"lr": 3e-4}}
HASH = hashlib.sha256(b"config-a").hexdigest()


def resolve(registry, tmp_path, force=False, config_hash=HASH, **kw):
    return registry.resolve(config_hash, CONFIG, "rigid", 1, force, tmp_path / "artifacts", **kw)


def count(engine, table):
    with engine.connect() as conn:
        return conn.execute(select(func.count()).select_from(table)).scalar_one()


def test_new_run_is_claimed_with_provenance_and_artifact_dir(engine, tmp_path):
    registry = RunRegistry(engine)
    resolution = resolve(registry, tmp_path, study_name="s", trial_number=3)
    run = resolution.record
    assert resolution.action == "new"
    assert run.status == "running" and run.pid > 0 and run.host == socket.gethostname()
    assert run.config == CONFIG and run.seed == 1 and run.trial_number == 3
    assert run.artifact_dir == str(tmp_path / "artifacts" / f"run_{run.id:05d}_{HASH[:10]}")
    assert (tmp_path / "artifacts" / f"run_{run.id:05d}_{HASH[:10]}").is_dir()
    assert run.started_at.tzinfo is not None and run.heartbeat_at.utcoffset() == timedelta(0)
    assert "sqlalchemy" in run.package_versions
    assert run.code_commit is None or len(run.code_commit) == 40
    # the CPU, as this process sees it (a seed fixes a training on one CPU)
    assert run.machine["cpus"] == os.cpu_count()
    assert run.machine["torch_cpu_capability"] == torch.backends.cpu.get_cpu_capability()
    assert run.machine["cpu"] is None or isinstance(run.machine["cpu"], str)


def test_completed_run_is_cached_without_change(engine, tmp_path):
    registry = RunRegistry(engine)
    run_id = resolve(registry, tmp_path).record.id
    registry.set_checkpoint(run_id, 10)
    registry.complete(run_id)
    before = registry.get(run_id)
    resolution = resolve(registry, tmp_path)
    assert resolution.action == "cached"
    assert resolution.record == before == registry.get(run_id)
    assert before.status == "completed" and before.finished_at is not None


def test_force_rerun_deletes_results_and_reclaims(engine, tmp_path):
    registry = RunRegistry(engine)
    run_id = resolve(registry, tmp_path).record.id
    write_iteration(
        engine,
        run_id,
        0,
        mean_reward=1.0,
        mean_episode_length=1.0,
        steps_per_s=1.0,
        iteration_time_s=1.0,
        reward_curriculum=1.0,
        terrain_difficulty=0.0,
        terms={"a": 1.0},
        extra={},
    )
    store_rollout(engine, {"run_id": run_id, "scenario": "slow", "index": 0}, joint_arrays(5))
    registry.set_checkpoint(run_id, 0)
    registry.complete(run_id)

    resolution = resolve(registry, tmp_path, force=True)
    assert resolution.action == "new" and resolution.record.id == run_id
    run = registry.get(run_id)
    assert run.status == "running" and run.finished_at is None
    assert run.last_checkpoint_iteration is None
    for table in (TrainIteration, Rollout, JointSample):
        assert count(engine, table) == 0


@pytest.mark.parametrize("end", ["fail", "interrupt"])
def test_failed_or_interrupted_run_resumes(engine, tmp_path, end):
    registry = RunRegistry(engine)
    run_id = resolve(registry, tmp_path).record.id
    registry.set_checkpoint(run_id, 7)
    if end == "fail":
        registry.fail(run_id, "CUDA out of memory")
        assert registry.get(run_id).error == "CUDA out of memory"
    else:
        registry.interrupt(run_id)
    assert registry.get(run_id).status == {"fail": "failed", "interrupt": "interrupted"}[end]
    resolution = resolve(registry, tmp_path)
    assert resolution.action == "resume"
    assert resolution.record.status == "running"
    assert resolution.record.last_checkpoint_iteration == 7, "resume needs the checkpoint"


def test_run_owned_by_a_live_process_is_waited_for(engine, tmp_path, db_url):
    worker = start("claim", db_url, HASH, tmp_path / "artifacts")
    try:
        assert read_message(worker)["action"] == "new"
        resolution = resolve(RunRegistry(engine), tmp_path)
        assert resolution.action == "wait"
        assert resolution.record.pid == worker.pid
    finally:
        worker.kill()
        worker.wait()


def test_dead_same_host_owner_is_marked_failed_at_once(engine, tmp_path, db_url):
    worker = start("claim", db_url, HASH, tmp_path / "artifacts")
    run_id = read_message(worker)["run_id"]
    worker.send_signal(signal.SIGKILL)
    worker.wait()
    registry = RunRegistry(engine, stale_after_s=3600)
    assert registry.wait_for(run_id, poll_s=0.01, timeout_s=5) == "failed"
    assert registry.get(run_id).error == (
        f"process {worker.pid} on host {socket.gethostname()} is gone"
    )
    assert resolve(registry, tmp_path).action == "resume"


def test_resolve_takes_over_a_dead_owner_directly(engine, tmp_path, db_url):
    worker = start("claim", db_url, HASH, tmp_path / "artifacts")
    read_message(worker)
    worker.kill()
    worker.wait()
    resolution = resolve(RunRegistry(engine, stale_after_s=3600), tmp_path)
    assert resolution.action == "resume"
    assert resolution.record.pid != worker.pid
    assert resolution.reason == f"process {worker.pid} on host {socket.gethostname()} is gone"


def test_pid_reused_by_another_process_is_not_the_owner(engine, tmp_path):
    registry = RunRegistry(engine)
    run_id = resolve(registry, tmp_path).record.id
    with engine.begin() as conn:  # our own (live) pid, but a different start time
        conn.execute(update(Run).where(Run.id == run_id).values(pid_start_ticks=1))
    assert registry.wait_for(run_id, poll_s=0.01, timeout_s=5) == "failed"


def test_stale_heartbeat_from_another_host_is_marked_failed(engine, tmp_path):
    other = RunRegistry(engine, host="node-17.cluster", pid=4242)
    run_id = resolve(other, tmp_path).record.id
    registry = RunRegistry(engine, stale_after_s=120)
    assert resolve(registry, tmp_path).action == "wait", "fresh heartbeat: alive"

    with engine.begin() as conn:
        old = utc_now() - timedelta(seconds=600)
        conn.execute(update(Run).where(Run.id == run_id).values(heartbeat_at=old))
    resolution = resolve(registry, tmp_path)
    assert resolution.action == "resume"
    assert resolution.record.host == socket.gethostname()
    with pytest.raises(LostClaimError):
        other.complete(run_id)


def test_wait_for_marks_stale_remote_owner_failed(engine, tmp_path):
    other = RunRegistry(engine, host="node-17.cluster", pid=4242)
    run_id = resolve(other, tmp_path).record.id
    with engine.begin() as conn:
        old = utc_now() - timedelta(seconds=30)
        conn.execute(update(Run).where(Run.id == run_id).values(heartbeat_at=old))
    registry = RunRegistry(engine)
    assert registry.wait_for(run_id, poll_s=0.01, stale_after_s=10) == "failed"
    assert "heartbeat of process 4242 on host node-17.cluster" in registry.get(run_id).error


def test_wait_for_returns_when_the_owner_completes(engine, tmp_path):
    registry = RunRegistry(engine)
    run_id = resolve(registry, tmp_path).record.id
    registry.complete(run_id)
    assert registry.wait_for(run_id, poll_s=0.01) == "completed"


def test_heartbeat_thread_refreshes_heartbeat_at(engine, tmp_path):
    registry = RunRegistry(engine)
    run_id = resolve(registry, tmp_path).record.id
    first = registry.get(run_id).heartbeat_at
    with Heartbeat(registry, run_id, period_s=0.05) as beat:
        time.sleep(0.3)
    assert not beat.lost
    assert registry.get(run_id).heartbeat_at > first
    assert not beat._thread.is_alive()


@pytest.mark.parametrize(
    ("raised", "status", "error"),
    [
        (None, "completed", None),
        (RunInterrupted("SIGTERM"), "interrupted", "interrupted by SIGTERM"),
        (KeyboardInterrupt(), "interrupted", "interrupted by SIGINT"),
        (ValueError("bad"), "failed", "ValueError: bad\nTraceback"),
    ],
    ids=["returns", "stop-signal", "ctrl-c", "raises"],
)
def test_claimed_marks_the_run_by_how_the_work_ends(engine, tmp_path, raised, status, error):
    registry = RunRegistry(engine)
    run_id = resolve(registry, tmp_path).record.id
    with contextlib.suppress(BaseException), registry.claimed(run_id):
        if raised is not None:
            raise raised
    run = registry.get(run_id)
    assert run.status == status and (run.error or "").startswith(error or "")
    assert (run.error is None) == (error is None)


def test_racing_processes_claim_exactly_once(engine, tmp_path, db_url):
    start_at = time.time() + 2.0  # all four resolve at the same instant
    workers = [start("claim", db_url, HASH, tmp_path / "artifacts", start_at) for _ in range(4)]
    try:
        messages = [read_message(w) for w in workers]
    finally:
        for w in workers:
            w.kill()
            w.wait()
    actions = sorted(m["action"] for m in messages)
    assert actions == ["new", "wait", "wait", "wait"]
    assert len({m["run_id"] for m in messages}) == 1
    assert count(engine, Run) == 1


def test_find_and_get_return_none_when_absent(engine):
    registry = RunRegistry(engine)
    assert registry.find(HASH) is None
    assert registry.get(12345) is None
