"""Everything a run needs from outside its config is checked before any work: the foot
mesh, the results folder, the database, a cached twin's transfer checkpoint."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sqlalchemy import create_engine, inspect, text

from lunarexp.config import ConfigError, compose
from lunarexp.pipeline import run_experiment, twin_config
from lunarexp.preflight import InputError, preflight

LUNAREXP = str(Path(sys.executable).parent / "lunarexp")
TINY = [
    "scale=smoke",
    "scale.num_envs=4",
    "scale.eval_traversals=1",
    "scale.eval_duration_scale=0.02",
    "ppo.num_steps_per_env=4",
    "runtime.progress=false",
]


def _cfg(tmp_path, *overrides):
    return compose(
        [
            f"db.url=sqlite:///{tmp_path}/runs.db",
            f"results_dir={tmp_path}/results",
            *TINY,
            *overrides,
        ]
    )


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_broken_foot_mesh_is_named_before_the_database_is_touched(tmp_path):
    bad = tmp_path / "broken_foot.obj"
    bad.write_text("this is not a mesh\n")
    cfg = _cfg(tmp_path, "contact=soft", f"contact.foot_mesh={bad}")
    with pytest.raises(InputError, match=r"contact\.foot_mesh: .*broken_foot\.obj"):
        preflight(cfg, twin_config(cfg))
    assert not (tmp_path / "runs.db").exists()


def test_missing_foot_mesh_file_is_named_by_validation(tmp_path):
    with pytest.raises(ConfigError, match=r"contact\.foot_mesh = .*nowhere\.stl': no such file"):
        _cfg(tmp_path, "contact=soft", f"contact.foot_mesh={tmp_path}/nowhere.stl")


def test_unreachable_database_is_named_without_its_password(tmp_path):
    url = f"postgresql+psycopg://user:secret@127.0.0.1:{_closed_port()}/db"
    cfg = _cfg(tmp_path, f"db.url={url}")
    with pytest.raises(InputError, match=r"db\.url=.*127\.0\.0\.1.*cannot open") as info:
        preflight(cfg)
    assert "secret" not in str(info.value)


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into a read-only folder")
def test_unwritable_results_dir_is_named(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        with pytest.raises(InputError, match="results_dir=.*locked.*not writable"):
            preflight(_cfg(tmp_path, f"results_dir={locked}/results"))
    finally:
        locked.chmod(0o700)


def test_results_dir_under_a_file_is_named(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(InputError, match="results_dir=.*a_file.*not writable"):
        preflight(_cfg(tmp_path, f"results_dir={blocker}/results"))


@pytest.mark.slow
def test_cached_twin_without_its_transfer_checkpoint_is_refused_before_training(tmp_path):
    twin = run_experiment(_cfg(tmp_path, "scale.iterations=2"))
    for path in Path(twin.artifact_dir, "checkpoints").glob("*.pt"):
        path.unlink()
    with pytest.raises(
        InputError, match=f"rigid twin run {twin.id} is completed but its checkpoint at iteration"
    ):
        run_experiment(_cfg(tmp_path, "scale.iterations=2", "contact=soft"))
    engine = create_engine(f"sqlite:///{tmp_path}/runs.db")
    with engine.connect() as conn:
        assert conn.execute(text("select count(*) from runs")).scalar() == 1, "no soft row"
    engine.dispose()


@pytest.mark.slow
def test_broken_mesh_soft_run_fails_in_seconds_with_one_line_and_no_run(tmp_path):
    bad = tmp_path / "broken_foot.obj"
    bad.write_text("this is not a mesh\n")
    args = [
        LUNAREXP,
        f"db.url=sqlite:///{tmp_path}/runs.db",
        f"results_dir={tmp_path}/results",
        *TINY,
        "contact=soft",
        f"contact.foot_mesh={bad}",
    ]
    env = {
        k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "LUNAREXP_TRACEBACK")
    }
    t0 = time.monotonic()
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120, env=env)
    elapsed_s = time.monotonic() - t0
    assert proc.returncode == 2, proc.stderr
    database, *lines = proc.stderr.strip().splitlines()  # the first line names the database
    assert database.startswith(f"lunarexp: database sqlite:///{tmp_path}/runs.db")
    assert len(lines) == 1 and "contact.foot_mesh" in lines[0] and "broken_foot.obj" in lines[0]
    assert "Traceback" not in proc.stderr
    assert elapsed_s < 60, "nothing trains before the check"
    db = tmp_path / "runs.db"
    if db.exists():
        engine = create_engine(f"sqlite:///{db}")
        tables = inspect(engine).get_table_names()
        if "runs" in tables:
            with engine.connect() as conn:
                assert conn.execute(text("select count(*) from runs")).scalar() == 0
        engine.dispose()

    full = subprocess.run(
        args, capture_output=True, text=True, timeout=120, env={**env, "LUNAREXP_TRACEBACK": "1"}
    )
    assert full.returncode != 0 and "Traceback" in full.stderr
