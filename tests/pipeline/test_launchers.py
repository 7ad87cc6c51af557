"""Hydra multirun launchers: joblib on one machine, submitit with its local executor."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text

LUNAREXP = str(Path(sys.executable).parent / "lunarexp")
TINY = [
    "scale.num_envs=4",
    "scale.iterations=2",
    "scale.eval_traversals=1",
    "scale.eval_duration_scale=0.02",
    "ppo.num_steps_per_env=4",
    "runtime.progress=false",
]

pytestmark = pytest.mark.slow


def _runs(db: Path):
    eng = create_engine(f"sqlite:///{db}")
    with eng.connect() as conn:
        rows = conn.execute(
            text("select id, contact, seed, status, parent_run_id from runs")
        ).fetchall()
        its = conn.execute(
            text("select run_id, count(*) from train_iterations group by run_id")
        ).fetchall()
    eng.dispose()
    return rows, dict(its)


def test_joblib_sweep_of_contact_and_seed_trains_each_rigid_twin_once(tmp_path):
    db = tmp_path / "sweep.db"
    proc = subprocess.run(
        [
            LUNAREXP,
            "-m",
            "contact=rigid,soft",
            "seed=0,1",
            "hydra/launcher=joblib",
            "hydra.launcher.n_jobs=2",
            f"db.url=sqlite:///{db}",
            f"results_dir={tmp_path}",
            *TINY,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows, iterations = _runs(db)
    assert sorted((r[1], r[2]) for r in rows) == [
        ("rigid", 0),
        ("rigid", 1),
        ("soft", 0),
        ("soft", 1),
    ]
    assert all(r[3] == "completed" for r in rows)
    rigid = {r[2]: r[0] for r in rows if r[1] == "rigid"}
    for r in rows:
        if r[1] == "soft":
            assert r[4] == rigid[r[2]]  # transferred from the twin with its own seed
    # a twin trained twice would have rewritten its rows; "starting" would appear twice
    for run_id in rigid.values():
        assert iterations[run_id] == 2
        assert proc.stdout.count(f"starting run {run_id} (rigid") == 1


def test_submitit_local_executor_runs_a_sweep(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    db = tmp_path / "submitit.db"
    proc = subprocess.run(
        [
            LUNAREXP,
            "-m",
            "seed=0,1",
            "hydra/launcher=submitit_local",
            "hydra.launcher.timeout_min=10",
            f"db.url=sqlite:///{db}",
            f"results_dir={tmp_path}",
            *TINY,
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows, _ = _runs(db)
    assert sorted((r[1], r[2], r[3]) for r in rows) == [
        ("rigid", 0, "completed"),
        ("rigid", 1, "completed"),
    ]
