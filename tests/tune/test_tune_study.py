"""End-to-end studies on a tmp SQLite database at a tiny scale (real training runs).

Times on 2 shared cores: a trial (rigid + soft run) takes 10-25 s.
"""

from __future__ import annotations

from datetime import UTC, datetime

import optuna
import pytest
from optuna.trial import TrialState
from sqlalchemy import select
from sqlalchemy.orm import Session

import lunarexp.config
from lunarexp.cli.tune import main as tune_main
from lunarexp.db import Run, TrainIteration, open_db
from lunarexp.tune.settings import TuneSettings
from lunarexp.tune.storage import open_storage
from lunarexp.tune.workers import run_study, work

from .conftest import tiny_overrides

pytestmark = pytest.mark.slow


def _settings(db_url, root, study, **kw) -> TuneSettings:
    return TuneSettings(
        db_url=db_url, study=study, overrides=tiny_overrides(root), sampler_seed=0, **kw
    )


def _runs(db_url, study):
    engine = open_db(db_url)
    with Session(engine) as session:
        rows = session.scalars(select(Run).where(Run.study_name == study).order_by(Run.id)).all()
        session.expunge_all()
    engine.dispose()
    return rows


def _trials(db_url, study):
    return optuna.load_study(study_name=study, storage=open_storage(db_url, None)).trials


@pytest.fixture(scope="module")
def resumed_study(tmp_path_factory):
    """One trial, then the same command again: a study of two trials (~40 s)."""
    root = tmp_path_factory.mktemp("study")
    url = f"sqlite:///{root / 'lunarexp.db'}"
    settings = _settings(url, root, "smoke")
    run_study(settings, 1)
    assert len(_trials(url, "smoke")) == 1
    run_study(settings, 1)
    return url, root


def test_rerun_of_a_study_resumes_it(resumed_study):
    url, _ = resumed_study
    trials = _trials(url, "smoke")
    assert [t.number for t in trials] == [0, 1]
    assert all(t.state == TrialState.COMPLETE for t in trials)


def test_trials_record_both_scores_and_the_objective_is_their_minimum(resumed_study):
    url, _ = resumed_study
    for t in _trials(url, "smoke"):
        a = t.user_attrs
        assert t.value == pytest.approx(min(a["score_rigid"], a["score_soft"]))
        assert set(a["weights"]) == {k.removeprefix("reward.") for k in t.params}
        assert sorted(t.intermediate_values) == [1, 2]  # the rigid run's iterations


def test_both_runs_of_a_trial_are_linked_to_study_and_trial(resumed_study):
    url, _ = resumed_study
    runs = _runs(url, "smoke")
    assert sorted((r.trial_number, r.contact) for r in runs) == [
        (0, "rigid"),
        (0, "soft"),
        (1, "rigid"),
        (1, "soft"),
    ]
    assert all(r.status == "completed" for r in runs)
    by_trial = {t.number: t.user_attrs for t in _trials(url, "smoke")}
    for r in runs:
        assert by_trial[r.trial_number][f"run_id_{r.contact}"] == r.id
        if r.contact == "soft":  # trained from this trial's rigid run
            assert r.parent_run_id == by_trial[r.trial_number]["run_id_rigid"]


def test_export_writes_a_reward_preset_that_composes(resumed_study, capsys):
    url, root = resumed_study

    tune_main(["--db", url, "--study", "smoke", "--export"])

    conf = root / "results" / "presets"  # under the study's results_dir (tiny_overrides)
    assert (conf / "reward" / "tuned_smoke.yaml").is_file()
    assert f"use: lunarexp --config-dir {conf} reward=tuned_smoke" in capsys.readouterr().out
    study = optuna.load_study(study_name="smoke", storage=open_storage(url, None))
    best = study.best_trial
    cfg = lunarexp.config.compose([f"hydra.searchpath=[file://{conf}]", "reward=tuned_smoke"])
    report = lunarexp.config.compose([]).reward
    assert cfg.reward.name == "tuned_smoke"
    for term, w in report.weights.items():
        assert cfg.reward.weights[term] == best.user_attrs["weights"].get(term, w)
    assert list(cfg.reward.smoothing) == list(report.smoothing)
    assert cfg.reward.params == report.params
    assert not (lunarexp.config.CONF_DIR / "reward" / "tuned_smoke.yaml").exists()


class AlwaysPrune(optuna.pruners.BasePruner):
    def prune(self, study, trial) -> bool:
        return True


def test_a_pruned_trial_stops_its_rigid_run_after_the_first_report(db_url, tmp_path):
    settings = TuneSettings(
        db_url=db_url,
        study="prune",
        sampler_seed=0,
        overrides=(*tiny_overrides(tmp_path), "scale.iterations=3"),
    )
    run_study(settings, 1, pruner=AlwaysPrune())

    (trial,) = _trials(db_url, "prune")
    assert trial.state == TrialState.PRUNED
    assert list(trial.intermediate_values) == [1]
    (run,) = _runs(db_url, "prune")  # no soft run after a pruned rigid run
    assert run.contact == "rigid" and run.status == "failed"
    assert run.error.startswith("stopped: pruned by optuna study prune trial 0 at iteration 1")
    engine = open_db(db_url)
    with engine.connect() as conn:
        its = (
            conn.execute(select(TrainIteration.iteration).where(TrainIteration.run_id == run.id))
            .scalars()
            .all()
        )
    assert its == [1]


def test_a_failing_trial_is_recorded_and_the_study_goes_on(db_url, tmp_path, monkeypatch):
    import lunarexp.pipeline

    real = lunarexp.pipeline.run_experiment
    calls = []

    def first_call_raises(cfg, **kw):
        calls.append(kw["trial_number"])
        if len(calls) == 1:
            raise RuntimeError("simulated divergence in training")
        return real(cfg, **kw)

    monkeypatch.setattr(lunarexp.pipeline, "run_experiment", first_call_raises)
    run_study(_settings(db_url, tmp_path, "fail"), 2)

    failed, done = _trials(db_url, "fail")
    assert failed.state == TrialState.FAIL
    assert failed.user_attrs["error"] == "RuntimeError: simulated divergence in training"
    assert done.state == TrialState.COMPLETE


def test_two_worker_processes_share_one_sqlite_study(db_url, tmp_path):
    run_study(_settings(db_url, tmp_path, "par"), 2, workers=2)

    trials = _trials(db_url, "par")
    assert sorted(t.number for t in trials) == [0, 1]
    assert all(t.state == TrialState.COMPLETE for t in trials)
    runs = _runs(db_url, "par")
    assert sorted((r.trial_number, r.contact) for r in runs) == [
        (0, "rigid"),
        (0, "soft"),
        (1, "rigid"),
        (1, "soft"),
    ]
    assert len({r.pid for r in runs}) == 2  # each trial ran in its own worker


def test_a_trial_whose_worker_died_is_failed_and_requeued(db_url, tmp_path, monkeypatch):
    import time

    import lunarexp.pipeline

    settings = _settings(db_url, tmp_path, "stale", heartbeat_s=1)
    study = run_study(settings, 0)
    # A worker that started trial 0, beat its heart once, then was killed.
    storage = open_storage(db_url, heartbeat_s=1)
    trial_id = storage.create_new_trial(study._study_id)
    dist = optuna.distributions.FloatDistribution(0.008, 0.8, log=True)
    storage.set_trial_param(trial_id, "reward.action_rate", 0.08, dist)
    storage.record_heartbeat(trial_id)
    time.sleep(3.5)  # past the grace period (2 heartbeats; SQLite clocks in whole seconds)

    def refuse(cfg, **kw):
        raise RuntimeError("not training in this test")

    monkeypatch.setattr(lunarexp.pipeline, "run_experiment", refuse)
    work(settings, 1)

    stale, retry = _trials(db_url, "stale")
    assert stale.state == TrialState.FAIL
    assert retry.system_attrs["failed_trial"] == 0
    assert retry.params["reward.action_rate"] == 0.08  # the same weights, run again


def test_an_interrupted_trial_is_queued_again_with_its_weights(db_url, tmp_path, monkeypatch):
    import lunarexp.pipeline
    from lunarexp.signals import RunInterrupted

    def sigterm(cfg, **kw):
        raise RunInterrupted("SIGTERM")

    monkeypatch.setattr(lunarexp.pipeline, "run_experiment", sigterm)
    settings = _settings(db_url, tmp_path, "sigterm")
    with pytest.raises(RunInterrupted):
        run_study(settings, 2)  # the worker stops at the first interrupted trial

    interrupted, queued = _trials(db_url, "sigterm")
    assert interrupted.state == TrialState.FAIL
    assert interrupted.user_attrs["error"] == "interrupted by SIGTERM"
    assert queued.state == TrialState.WAITING
    assert queued.user_attrs["retry_of"] == 0
    assert queued.system_attrs["fixed_params"] == interrupted.params


def test_the_evaluation_objective_scores_each_run_by_its_traversals(db_url, tmp_path):
    from lunarexp.tune.score import evaluation_score

    run_study(_settings(db_url, tmp_path, "evalobj", objective="evaluation"), 1)
    (trial,) = _trials(db_url, "evalobj")
    assert trial.state == TrialState.COMPLETE
    engine = open_db(db_url)
    a = trial.user_attrs
    assert a["score_rigid"] == evaluation_score(engine, a["run_id_rigid"])
    assert a["score_soft"] == evaluation_score(engine, a["run_id_soft"])
    assert trial.value == min(a["score_rigid"], a["score_soft"])
    with pytest.raises(Exception, match="another objective"):
        run_study(_settings(db_url, tmp_path, "evalobj"), 0)  # resumed as 'training'


def test_sigterm_to_the_parent_stops_every_worker_and_requeues_their_trials(db_url, tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    overrides = [o for o in tiny_overrides(tmp_path) if not o.startswith("scale.iterations")]
    cmd = [
        sys.executable,
        "-m",
        "lunarexp.cli.tune",
        "--db",
        db_url,
        "--study",
        "term",
        "--trials",
        "2",
        "--workers",
        "2",
        "--seed",
        "0",
        *overrides,
        "scale.iterations=400",
    ]  # long enough to be caught training
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    running = []
    while time.monotonic() < deadline and len(running) < 2:
        time.sleep(1)
        running = (
            [r for r in _runs(db_url, "term") if r.status == "running"]
            if (tmp_path / "lunarexp.db").exists()
            else []
        )
    assert len(running) == 2, "both workers should be training"
    signalled_at = datetime.now(UTC)
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, out
    for run in running:  # no worker left training as an orphan
        with pytest.raises(ProcessLookupError):
            os.kill(run.pid, 0)
    # A worker may have finished its trial's rigid run before the signal (its soft run is
    # then the one caught): that run stays completed. Nothing completes after the signal,
    # nothing is left running, and each worker's current run is interrupted.
    after = _runs(db_url, "term")
    assert {r.status for r in after} <= {"interrupted", "completed"}
    assert all(r.finished_at <= signalled_at for r in after if r.status == "completed")
    assert sum(r.status == "interrupted" for r in after) == 2
    trials = _trials(db_url, "term")
    assert sorted(t.state.name for t in trials) == ["FAIL", "FAIL", "WAITING", "WAITING"]
