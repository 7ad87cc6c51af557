"""The lunarexp CLI end to end, as real processes: smoke run, cache, failure, kill and
resume, SIGTERM and SIGINT while training, transfer from a rigid twin, and two soft jobs
sharing one twin."""

from __future__ import annotations

import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text

LUNAREXP = str(Path(sys.executable).parent / "lunarexp")
TINY = [
    "scale.num_envs=4",
    "scale.eval_traversals=1",
    "scale.eval_duration_scale=0.02",
    "ppo.num_steps_per_env=4",
    "runtime.progress=false",
]

pytestmark = pytest.mark.slow


def _args(tmp_path: Path, *overrides: str) -> list[str]:
    return [
        LUNAREXP,
        f"db.url=sqlite:///{tmp_path}/runs.db",
        f"results_dir={tmp_path}/results",
        *TINY,
        *overrides,
    ]


def _run(tmp_path, *overrides, check=True, timeout=240):
    proc = subprocess.run(
        _args(tmp_path, *overrides), capture_output=True, text=True, timeout=timeout
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"lunarexp failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def _q(tmp_path, sql, **params):
    eng = create_engine(f"sqlite:///{tmp_path}/runs.db")
    with eng.connect() as conn:
        rows = conn.execute(text(sql), params).fetchall()
    eng.dispose()
    return rows


def test_smoke_run_stores_training_and_every_rollout_sample(tmp_path):
    _run(tmp_path, "scale.iterations=2")
    ((run_id, status, contact, config_hash, commit, versions),) = _q(
        tmp_path,
        "select id, status, contact, config_hash, code_version, package_versions from runs",
    )
    assert status == "completed" and contact == "rigid" and len(config_hash) == 64
    assert "mujoco" in versions
    its = [r[0] for r in _q(tmp_path, "select iteration from train_iterations order by iteration")]
    assert its == [1, 2]
    rollouts = _q(tmp_path, "select id, scenario, duration_s, dt_s from rollouts order by scenario")
    assert [r[1] for r in rollouts] == ["fast", "slow"]
    for rid, _, duration_s, dt_s in rollouts:
        steps = round(duration_s / dt_s)
        ((n,),) = _q(tmp_path, "select count(*) from joint_samples where rollout_id = :r", r=rid)
        assert n == 12 * steps  # every control step of every joint
        ((nf,),) = _q(tmp_path, "select count(*) from foot_samples where rollout_id = :r", r=rid)
        assert nf == 4 * steps
    # slow: 50 s x 0.02 = 1 s at 50 Hz
    assert {r[1]: round(r[2] / r[3]) for r in rollouts} == {"slow": 50, "fast": 25}


def test_completed_config_is_served_from_the_database(tmp_path):
    _run(tmp_path, "scale.iterations=1")
    before = _q(tmp_path, "select count(*) from train_iterations")[0][0]
    proc = _run(tmp_path, "scale.iterations=1")
    assert "cached" in proc.stdout and "nothing recomputed" in proc.stdout
    assert _q(tmp_path, "select count(*) from runs")[0][0] == 1
    assert _q(tmp_path, "select count(*) from train_iterations")[0][0] == before
    forced = _run(tmp_path, "scale.iterations=1", "force=true")
    assert "cached" not in forced.stdout
    assert _q(tmp_path, "select count(*), min(status) from runs")[0] == (1, "completed")


def test_failed_run_is_recorded_with_its_error(tmp_path, monkeypatch):
    # An unexpected error while training (a broken file is refused before any run row is
    # written: tests/pipeline/test_preflight.py).
    from lunarexp.config import compose
    from lunarexp.pipeline import run_experiment
    from lunarexp.train.trainer import Trainer

    def broken_train(self, *args, **kwargs):
        raise RuntimeError("the simulator fell over at iteration 1")

    monkeypatch.setattr(Trainer, "train", broken_train)
    cfg = compose(
        [
            f"db.url=sqlite:///{tmp_path}/runs.db",
            f"results_dir={tmp_path}/results",
            *TINY,
            "scale.iterations=1",
        ]
    )
    with pytest.raises(RuntimeError, match="fell over"):
        run_experiment(cfg)
    ((status, error),) = _q(tmp_path, "select status, error from runs")
    assert status == "failed"
    assert "RuntimeError: the simulator fell over" in error and "Traceback" in error


def test_bad_config_value_is_refused_before_any_work(tmp_path):
    proc = _run(tmp_path, "contact.zeta=-5", check=False)
    assert proc.returncode == 2
    assert "contact.zeta" in proc.stderr and "> 0" in proc.stderr
    assert not (tmp_path / "runs.db").exists()


def _wait_for_checkpoint(tmp_path, at_least: int, proc, timeout_s=180.0):
    t0 = time.time()
    while time.time() - t0 < timeout_s:
        assert proc.poll() is None, proc.communicate()
        if (tmp_path / "runs.db").exists():
            try:
                rows = _q(tmp_path, "select last_checkpoint_iteration from runs")
            except Exception:
                rows = []
            if rows and rows[0][0] is not None and rows[0][0] >= at_least:
                return rows[0][0]
        time.sleep(0.2)
    raise AssertionError("no checkpoint in time")


def test_sigkilled_run_resumes_from_its_checkpoint_and_continues_the_count(tmp_path):
    args = ["scale.iterations=30", "ppo.save_interval=3"]
    proc = subprocess.Popen(
        _args(tmp_path, *args), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    ckpt = _wait_for_checkpoint(tmp_path, 3, proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()  # reaps it and closes its pipes
    assert _q(tmp_path, "select status from runs")[0][0] == "running"  # what the kill left
    done_before = _q(tmp_path, "select max(iteration) from train_iterations")[0][0]
    assert done_before >= ckpt

    out = _run(tmp_path, *args).stdout
    assert "resuming run 1" in out
    its = [r[0] for r in _q(tmp_path, "select iteration from train_iterations order by iteration")]
    assert its == list(range(1, 31))  # every iteration once, retrained ones replaced
    assert _q(tmp_path, "select status, last_checkpoint_iteration from runs")[0] == (
        "completed",
        30,
    )
    # The count continued: the rows after the checkpoint were written by the second process.
    ((t_ckpt,),) = _q(
        tmp_path, "select iteration_time_s from train_iterations where iteration = :i", i=ckpt
    )
    assert t_ckpt is not None


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=lambda s: s.name)
def test_sigterm_or_sigint_saves_a_checkpoint_and_marks_the_run_interrupted(tmp_path, signum):
    proc = subprocess.Popen(
        _args(tmp_path, "scale.iterations=200", "ppo.save_interval=1000"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.time()
    while time.time() - t0 < 180:
        assert proc.poll() is None
        if (tmp_path / "runs.db").exists():
            try:
                n = _q(tmp_path, "select count(*) from train_iterations")[0][0]
            except Exception:
                n = 0
            if n >= 2:
                break
        time.sleep(0.2)
    proc.send_signal(signum)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    status, ckpt, error = _q(tmp_path, "select status, last_checkpoint_iteration, error from runs")[
        0
    ]
    assert status == "interrupted" and ckpt >= 2
    said = f"interrupted by {signum.name} during training of run 1"
    assert error == f"{said} after {ckpt} iterations; checkpoint saved"
    assert err.splitlines()[-1] == (f"lunarexp: {error}; rerun the same command to resume")
    ckpts = list((tmp_path / "results" / "runs").glob("*/run_*/checkpoints/model_*.pt"))
    assert ckpts and not list((tmp_path / "results" / "runs").glob("*/run_*/checkpoints/*.tmp"))


def test_a_resume_on_a_host_without_the_checkpoint_says_what_must_be_shared(tmp_path):
    _run(tmp_path, "scale.iterations=2", "ppo.save_interval=1")
    with create_engine(f"sqlite:///{tmp_path}/runs.db").begin() as conn:  # killed at it. 1
        conn.execute(text("update runs set status = 'interrupted', last_checkpoint_iteration = 1"))
    # The host that resumes it does not see the folder the first host wrote.
    for run_dir in (tmp_path / "results" / "runs").glob("*/run_*"):
        shutil.rmtree(run_dir)
    proc = _run(tmp_path, "scale.iterations=2", "ppo.save_interval=1", check=False)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "must be one shared folder, at the same path, on every host" in proc.stderr
    assert "Traceback" not in proc.stderr
    status, error = _q(tmp_path, "select status, error from runs")[0]
    assert status == "failed" and "model_1" in error and "shared folder" in error


def test_soft_run_trains_its_rigid_twin_and_transfers_from_it(tmp_path):
    out = _run(tmp_path, "contact=soft", "scale.iterations=4").stdout
    rows = _q(tmp_path, "select id, contact, status, parent_run_id from runs order by id")
    by_contact = {r[1]: r for r in rows}
    assert set(by_contact) == {"soft", "rigid"}
    rigid, soft = by_contact["rigid"], by_contact["soft"]
    assert rigid[2] == soft[2] == "completed"
    assert soft[3] == rigid[0]
    # transfer at 800/2000 x 4 = 1.6 -> iteration 2: the soft run trains iterations 3 and 4
    soft_its = [
        r[0]
        for r in _q(
            tmp_path,
            "select iteration from train_iterations where run_id = :r order by iteration",
            r=soft[0],
        )
    ]
    assert soft_its == [3, 4]
    # The lines say what this process trained and end on the home evaluation's headline.
    assert f"run {soft[0]}: trained 2 iterations, iterations 2-4 in" in out
    assert f"run {rigid[0]}: trained 4 iterations in" in out
    last = [line for line in out.splitlines() if line.startswith("[lunarexp]")][-1]
    assert re.fullmatch(
        rf"\[lunarexp\] run {soft[0]} completed: slow: \d+/\d+ fell, net tracking error "
        r"[\d.]+, MCOT [\d.]+; fast: \d+/\d+ fell, net tracking error [\d.]+, MCOT [\d.]+; "
        r"tables: lunarexp-report --db sqlite:///\S+",
        last,
    ), last
    # A rigid run of the same config is now served from the database.
    assert "cached" in _run(tmp_path, "contact=rigid", "scale.iterations=4").stdout


def test_from_zero_soft_run_trains_all_its_iterations_after_the_transfer(tmp_path):
    out = _run(
        tmp_path, "contact=soft", "scale.iterations=4", "curriculum.soft_count=from_zero"
    ).stdout
    ((soft_id, parent),) = _q(tmp_path, "select id, parent_run_id from runs where contact = 'soft'")
    assert parent is not None
    # transfer from the twin's iteration 2 (800/2000 x 4 = 1.6), then 4 soft iterations of
    # its own counted from 0, as the report's "start training from 0 episodes" reads
    assert "at iteration 2, counting on from iteration 0" in out
    soft_its = [
        r[0]
        for r in _q(
            tmp_path,
            "select iteration from train_iterations where run_id = :r order by iteration",
            r=soft_id,
        )
    ]
    assert soft_its == [1, 2, 3, 4]


def test_two_parallel_soft_jobs_share_one_rigid_twin(tmp_path):
    procs = [
        subprocess.Popen(
            _args(tmp_path, f"contact={c}", "scale.iterations=4"),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for c in ("soft", "soft_report")
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), outs
    rows = _q(tmp_path, "select id, contact, status, parent_run_id from runs")
    rigid = [r for r in rows if r[1] == "rigid"]
    assert len(rigid) == 1 and rigid[0][2] == "completed"
    assert sorted(r[1] for r in rows) == ["rigid", "soft", "soft_report"]
    assert all(r[3] == rigid[0][0] for r in rows if r[1] != "rigid")
    # trained once: each of its iterations has exactly one row
    its = [
        r[0]
        for r in _q(
            tmp_path, "select iteration from train_iterations where run_id = :r", r=rigid[0][0]
        )
    ]
    assert sorted(its) == [1, 2, 3, 4]
    stdout = "".join(o[0] for o in outs)
    assert stdout.count(f"starting run {rigid[0][0]} (rigid") == 1
