"""``lunarexp-eval`` end to end: a stored policy evaluated on another ground is an
evaluation of its own (cached when asked again, left out of the run's report tables), a
sweep over contact models, an evaluation that fails half-way, and the refusals."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text

LUNAREXP = str(Path(sys.executable).parent / "lunarexp")
LUNAREXP_EVAL = str(Path(sys.executable).parent / "lunarexp-eval")
TINY = [
    "scale.num_envs=4",
    "scale.eval_traversals=1",
    "scale.eval_duration_scale=0.02",
    "ppo.num_steps_per_env=4",
    "runtime.progress=false",
]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """(folder, database URL) with run 1: a rigid policy trained for one iteration, its home
    evaluation 1 (one slow and one fast traversal)."""
    folder = tmp_path_factory.mktemp("eval_cli")
    url = f"sqlite:///{folder}/runs.db"
    subprocess.run(
        [LUNAREXP, f"db.url={url}", f"results_dir={folder}/results", *TINY, "scale.iterations=1"],
        check=True,
        capture_output=True,
        timeout=300,
    )
    return folder, url


def _eval(trained, *args, check=True):
    folder, url = trained
    proc = subprocess.run(
        [
            LUNAREXP_EVAL,
            "--db",
            url,
            *args,
            f"results_dir={folder}/results",
            "runtime.progress=false",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    if check and proc.returncode != 0:
        raise AssertionError(
            f"lunarexp-eval failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
        )
    return proc


def _q(trained, sql, **params):
    engine = create_engine(trained[1])
    with engine.begin() as conn:
        result = conn.execute(text(sql), params)
        rows = result.fetchall() if result.returns_rows else []
    engine.dispose()
    return rows


def test_another_friction_is_an_evaluation_of_its_own_and_is_then_served_cached(trained):
    _eval(trained, "--run", "1", "eval.friction=0.6")
    ((eid, status, home, overrides),) = _q(
        trained, "SELECT id, status, home, overrides FROM evaluations WHERE NOT home"
    )
    assert (status, home, overrides) == ("completed", 0, '["eval.friction=0.6"]')
    frictions = _q(
        trained,
        "SELECT evaluation_id, scenario, friction FROM rollouts "
        "WHERE run_id = 1 ORDER BY evaluation_id, scenario",
    )
    assert frictions == [
        (1, "fast", 0.3),
        (1, "slow", 0.3),
        (eid, "fast", 0.6),
        (eid, "slow", 0.6),
    ], "home rollouts kept beside the new ones"

    from lunarexp.report.queries import select_rollouts

    engine = create_engine(trained[1])
    with engine.connect() as conn:
        report = select_rollouts(conn)
    engine.dispose()
    assert sorted(report["rollout_id"]) == [1, 2], "the run's tables read its home rollouts"

    again = _eval(trained, "--run", "1", "eval.friction=0.6")
    assert "cached" in again.stdout and "nothing recomputed" in again.stdout
    assert _q(trained, "SELECT COUNT(*) FROM rollouts")[0][0] == 4


def test_a_sweep_over_contact_models_serves_the_home_ground_and_evaluates_the_other(trained):
    proc = _eval(trained, "--run", "1", "-m", "contact=rigid,soft")
    assert "cached: evaluation 1," in proc.stdout, "rigid is the run's own (home) evaluation"
    ((status, overrides),) = _q(
        trained, "SELECT status, overrides FROM evaluations WHERE contact = 'soft'"
    )
    assert (status, overrides) == ("completed", '["contact=soft"]')
    sinkage = _q(
        trained,
        "SELECT COUNT(f.sinkage_m) FROM foot_samples f "
        "JOIN rollouts ro ON ro.id = f.rollout_id "
        "JOIN evaluations e ON e.id = ro.evaluation_id WHERE e.contact = 'soft'",
    )
    assert sinkage[0][0] > 0, "soft ground: the feet sink"


def test_an_evaluation_failing_half_way_leaves_nothing_that_looks_finished(trained, monkeypatch):
    import lunarexp.evaluate.traversals as traversals
    from lunarexp.db import open_db
    from lunarexp.evaluate.cross import evaluate_stored_policy

    real_store, stored = traversals.store_rollouts, []

    def store_once_then_crash(*args, **kwargs):
        if stored:
            raise RuntimeError("the evaluator was killed")
        stored.append(real_store(*args, **kwargs))
        return stored[-1]

    engine = open_db(trained[1])
    monkeypatch.setattr(traversals, "store_rollouts", store_once_then_crash)
    with pytest.raises(RuntimeError, match="killed"):
        evaluate_stored_policy(engine, 1, ["eval.terrain_difficulty=0.1"], progress=False)
    ((eid, status, error),) = _q(
        trained,
        "SELECT id, status, error FROM evaluations WHERE overrides LIKE '%terrain_difficulty%'",
    )
    assert status == "failed" and "the evaluator was killed" in error
    assert stored and _q(
        trained, "SELECT COUNT(*) FROM rollouts WHERE evaluation_id = :e", e=eid
    ) == [(0,)], "the rollout it did write is gone"

    monkeypatch.setattr(traversals, "store_rollouts", real_store)
    redone = evaluate_stored_policy(engine, 1, ["eval.terrain_difficulty=0.1"], progress=False)
    engine.dispose()
    assert (redone.id, redone.status) == (eid, "completed")
    assert _q(trained, "SELECT COUNT(*) FROM rollouts WHERE evaluation_id = :e", e=eid) == [(2,)]


def _refused(trained, *args) -> str:
    proc = _eval(trained, *args, check=False)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    database, *lines = proc.stderr.strip().splitlines()  # the first line names the database
    assert database == f"lunarexp-eval: database {trained[1]}", proc.stderr
    assert len(lines) == 1 and lines[0].startswith("lunarexp-eval: "), proc.stderr
    return lines[0]


def test_refusals_are_one_line_with_exit_status_2(trained):
    before = _q(trained, "SELECT COUNT(*) FROM evaluations")
    assert "robot.thigh_m=0.26" in _refused(trained, "--run", "1", "robot.thigh_m=0.26")
    assert "env.control_hz=100" in _refused(trained, "--run", "1", "env.control_hz=100")
    assert "no run 99" in _refused(trained, "--run", "99", "contact=soft")
    assert "expected a run id" in _refused(trained, "--run", "one", "contact=soft")
    _q(
        trained,
        "INSERT INTO runs (config_hash, contact, seed, status, config, created_at) "
        "SELECT 'unfinished', contact, seed, 'failed', config, created_at FROM runs "
        "WHERE id = 1",
    )
    assert "is failed, not completed" in _refused(trained, "--run", "2", "contact=soft")
    ((artifacts,),) = _q(trained, "SELECT artifact_dir FROM runs WHERE id = 1")
    shutil.move(f"{artifacts}/checkpoints", f"{artifacts}/moved")
    try:
        assert "has no checkpoint" in _refused(trained, "--run", "1", "contact=soft_report")
    finally:
        shutil.move(f"{artifacts}/moved", f"{artifacts}/checkpoints")
    assert _q(trained, "SELECT COUNT(*) FROM evaluations") == before, "nothing registered"


def test_eval_help_describes_the_evaluation_not_training():
    proc = subprocess.run(
        [sys.executable, "-m", "lunarexp.cli.eval", "--help"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0
    assert proc.stdout.startswith("usage: lunarexp-eval [--db URL] --run ID")
    assert "train (rsl-rl PPO)" not in proc.stdout  # the training app's own help
