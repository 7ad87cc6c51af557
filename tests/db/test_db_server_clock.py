"""Heartbeats and staleness on the database server's clock: a host whose own clock is
wrong neither looks dead to the others nor declares their live runs dead."""

from __future__ import annotations

import hashlib
from datetime import timedelta

import pytest

from lunarexp.db import RunRegistry
from lunarexp.db import models as db_models
from lunarexp.db import registry as db_registry
from lunarexp.db.models import utc_now
from lunarexp.db.server_clock import read_server_now

HASH = hashlib.sha256(b"config-clock").hexdigest()
# Ten minutes is five times the registry's default stale-after (120 s): with host clocks,
# this skew alone would decide liveness.
SKEW = timedelta(minutes=10)


def resolve(registry, tmp_path):
    return registry.resolve(HASH, {"contact": "rigid"}, "rigid", 0, False, tmp_path / "a")


def skew_host_clock(monkeypatch, by: timedelta) -> None:
    """Shift the Python clock the registry stamped times with before it used the server's."""
    true_now = db_models.utc_now
    monkeypatch.setattr(db_models, "utc_now", lambda: true_now() + by)
    monkeypatch.setattr(db_registry, "utc_now", lambda: true_now() + by, raising=False)


def test_server_now_is_this_machines_utc_time(engine):
    # The test's database server runs on this machine: its clock is ours, to well under 1 s.
    with engine.connect() as conn:
        server = read_server_now(conn)
    assert server.utcoffset() == timedelta(0)
    assert abs((server - utc_now()).total_seconds()) < 1.0


@pytest.mark.parametrize("skew", [-SKEW, SKEW], ids=["owner-behind", "owner-ahead"])
def test_a_live_owner_with_a_skewed_clock_is_waited_for(engine, tmp_path, monkeypatch, skew):
    other = RunRegistry(engine, host="node-17.cluster", pid=4242, stale_after_s=120)
    with monkeypatch.context() as m:
        skew_host_clock(m, skew)
        run_id = resolve(other, tmp_path).record.id
        assert other.heartbeat(run_id)
    run = other.get(run_id)
    with engine.connect() as conn:
        age_s = (read_server_now(conn) - run.heartbeat_at).total_seconds()
    assert 0 <= age_s < 5, "stamped with the server's clock, not the skewed host's"
    assert resolve(RunRegistry(engine, stale_after_s=120), tmp_path).action == "wait"


def test_a_host_whose_clock_runs_ahead_does_not_declare_live_runs_dead(
    engine, tmp_path, monkeypatch
):
    other = RunRegistry(engine, host="node-17.cluster", pid=4242)
    run_id = resolve(other, tmp_path).record.id
    skew_host_clock(monkeypatch, SKEW)
    judge = RunRegistry(engine, stale_after_s=120)
    assert resolve(judge, tmp_path).action == "wait"
    with pytest.raises(TimeoutError):
        judge.wait_for(run_id, poll_s=0.01, timeout_s=0.2)
    assert judge.get(run_id).status == "running"
