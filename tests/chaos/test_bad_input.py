"""Bad input beyond the config, each refused with one line naming the file before any
work: a corrupt or truncated SQLite file, a database of a newer schema version, a
checkpoint of another robot or observation layout (resume, transfer, ``lunarexp-eval``),
a foot mesh that is not watertight. The command-line tools exit with status 2 for them,
as for every :class:`lunarexp.preflight.InputError` (:func:`lunarexp.cli.main.exit_status`);
two cases here run the real programs to pin that, the others call what they call."""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys

import pytest

from lunarexp.config import compose
from lunarexp.preflight import InputError, preflight

from .cases import REPO, copy_record

TINY = [
    "scale=smoke",
    "scale.num_envs=4",
    "scale.iterations=2",
    "scale.eval_traversals=1",
    "scale.eval_duration_scale=0.02",
    "ppo.num_steps_per_env=4",
    "runtime.progress=false",
]
"""Two iterations: checkpoints 1 (the transfer iteration, 800 of 2000 scaled to 2 and
rounded) and 2."""


def _overrides(folder, *extra) -> list[str]:
    return [f"db.url=sqlite:///{folder}/runs.db", f"results_dir={folder}/results", *TINY, *extra]


def _cli(program: str, args: list[str]) -> subprocess.CompletedProcess:
    module = {"lunarexp": "lunarexp.cli.main", "lunarexp-eval": "lunarexp.cli.eval"}[program]
    env = {
        k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "LUNAREXP_TRACEBACK")
    }
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    return subprocess.run(
        [sys.executable, "-m", module, *args], capture_output=True, text=True, env=env, timeout=300
    )


def _one_line(proc: subprocess.CompletedProcess, program: str) -> str:
    """The one line after the database line on stderr, for a refusal with status 2."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    database, *lines = proc.stderr.strip().splitlines()
    assert database.startswith(f"{program}: database "), proc.stderr
    assert len(lines) == 1, proc.stderr
    return lines[0]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A folder with run 1, a completed rigid smoke run of 2 iterations, and the final
    checkpoints of two policies it cannot use: ``other_robot.pt`` (thighs of 0.25 m
    instead of 0.22 m: the same tensor shapes) and ``other_layout.pt`` (it also observes
    the base linear velocity: 69 policy inputs instead of 66)."""
    from lunarexp.pipeline import run_experiment
    from lunarexp.train.checkpoints import checkpoint_path
    from lunarexp.train.trainer import Trainer

    folder = tmp_path_factory.mktemp("bad_input")
    run_experiment(compose(_overrides(folder)))
    for name, override in (
        ("other_robot", "robot.thigh_m=0.25"),
        ("other_layout", "env.policy_sees_base_linvel=true"),
    ):
        Trainer(compose(_overrides(folder, override)), folder / name).train()
        checkpoint_path(folder / name, 2).rename(folder / f"{name}.pt")
    return folder


@pytest.fixture
def record(recorded, tmp_path):
    """A copy of :func:`recorded` to damage; (folder, run 1's artifact folder)."""
    copy_record(recorded, tmp_path)
    for name in ("other_robot.pt", "other_layout.pt"):
        (tmp_path / name).write_bytes((recorded / name).read_bytes())
    conn = sqlite3.connect(tmp_path / "runs.db")
    ((artifact_dir,),) = conn.execute("SELECT artifact_dir FROM runs WHERE id = 1").fetchall()
    conn.close()
    return tmp_path, artifact_dir


def _damaged(path, how: str) -> bytes:
    data = path.read_bytes()
    if how == "truncated":
        data = data[: len(data) // 2]
    elif how == "zeroed header":
        data = bytes(100) + data[100:]
    else:  # another kind of file under the database's name
        data = b"name,value\n" * 100
    path.write_bytes(data)
    return data


@pytest.mark.parametrize("how", ["truncated", "zeroed header", "not a database"])
def test_a_corrupt_or_truncated_sqlite_file_is_refused_naming_it_and_left_as_it_is(
    record, how, capsys
):
    from lunarexp.cli.database import open_record

    folder, _ = record
    db = folder / "runs.db"
    damaged = _damaged(db, how)
    with pytest.raises(InputError) as info:
        preflight(compose(_overrides(folder, "seed=1")))
    message = str(info.value)
    assert f"SQLite file {db} is corrupt or truncated" in message and "\n" not in message
    # The readers (lunarexp-report, lunarexp-runs, ...) say the same in one line.
    assert open_record("lunarexp-report", f"sqlite:///{db}") is None
    said = capsys.readouterr().err.strip().splitlines()
    assert len(said) == 1 and f"SQLite file {db} is corrupt or truncated" in said[0]
    assert db.read_bytes() == damaged, "nothing written to it"


@pytest.mark.slow
def test_lunarexp_on_a_truncated_database_exits_2_with_one_line_before_training(record):
    folder, _ = record
    _damaged(folder / "runs.db", "truncated")
    proc = _cli("lunarexp", _overrides(folder, "seed=1"))
    line = _one_line(proc, "lunarexp")
    assert line.startswith(f"lunarexp: db.url=sqlite:///{folder}/runs.db: cannot open")
    assert f"SQLite file {folder}/runs.db is corrupt or truncated" in line
    assert "starting run" not in proc.stdout


def test_a_database_of_a_newer_schema_is_refused_naming_it_and_kept_at_its_version(record):
    from lunarexp.db import SCHEMA_VERSION

    folder, _ = record
    conn = sqlite3.connect(folder / "runs.db")
    conn.execute("UPDATE schema_info SET version = ?", (SCHEMA_VERSION + 1,))
    conn.commit()
    conn.close()
    with pytest.raises(InputError) as info:
        preflight(compose(_overrides(folder, "seed=1")))
    assert str(info.value) == (
        f"db.url=sqlite:///{folder}/runs.db: cannot open the database: database "
        f"sqlite:///{folder}/runs.db has schema version {SCHEMA_VERSION + 1}, but this "
        f"lunarexp supports up to version {SCHEMA_VERSION}; upgrade lunarexp "
        "(pip install -U lunarexp) to open it"
    )
    conn = sqlite3.connect(folder / "runs.db")
    assert conn.execute("SELECT version FROM schema_info").fetchall() == [(SCHEMA_VERSION + 1,)]
    conn.close()


def test_a_resume_from_a_checkpoint_of_another_robot_is_refused_naming_it(record):
    from lunarexp.pipeline import run_experiment

    folder, artifact_dir = record
    newest = f"{artifact_dir}/checkpoints/model_2.pt"
    os.replace(folder / "other_robot.pt", newest)
    conn = sqlite3.connect(folder / "runs.db")
    conn.execute("UPDATE runs SET status = 'interrupted'")
    conn.commit()
    before = conn.execute("SELECT count(*) FROM train_iterations").fetchall()
    with pytest.raises(InputError) as info:
        run_experiment(compose(_overrides(folder)))
    assert str(info.value) == (
        f"checkpoint {newest} holds a policy of another robot or observation layout: "
        "robot.thigh_m=0.22 (the checkpoint has 0.25)"
    )
    assert conn.execute("SELECT count(*) FROM train_iterations").fetchall() == before
    conn.close()


def test_a_transfer_from_a_twin_checkpoint_of_another_layout_is_refused_before_any_work(record):
    from lunarexp.pipeline import twin_config

    folder, artifact_dir = record
    transfer = f"{artifact_dir}/checkpoints/model_1.pt"
    os.replace(folder / "other_layout.pt", transfer)
    cfg = compose(_overrides(folder, "contact=soft"))
    with pytest.raises(InputError) as info:
        preflight(cfg, twin_config(cfg))
    assert str(info.value).startswith(
        f"rigid twin run 1: checkpoint {transfer} holds a policy of another robot or "
        "observation layout: env.policy_sees_base_linvel=False (the checkpoint has True)"
    )


@pytest.mark.slow
def test_lunarexp_eval_of_a_checkpoint_of_another_layout_exits_2_naming_it(record):
    folder, artifact_dir = record
    final = f"{artifact_dir}/checkpoints/model_2.pt"
    os.replace(folder / "other_layout.pt", final)
    url = f"sqlite:///{folder}/runs.db"
    args = ["--db", url, "--run", "1", "eval.friction=0.6", f"results_dir={folder}/results"]
    proc = _cli("lunarexp-eval", [*args, "runtime.progress=false"])
    line = _one_line(proc, "lunarexp-eval")
    assert line == (
        f"lunarexp-eval: checkpoint {final} holds a policy of another robot or observation "
        "layout: env.policy_sees_base_linvel=False (the checkpoint has True)"
    )
    conn = sqlite3.connect(folder / "runs.db")
    assert conn.execute("SELECT count(*) FROM evaluations").fetchall() == [(1,)], "home only"
    conn.close()


def test_a_foot_mesh_that_is_not_watertight_is_refused_naming_it_before_the_database(tmp_path):
    # A tetrahedron without its fourth face: three edges belong to one face only.
    mesh = tmp_path / "open_foot.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\n")
    cfg = compose(_overrides(tmp_path, "contact=soft", f"contact.foot_mesh={mesh}"))
    from lunarexp.pipeline import twin_config

    with pytest.raises(InputError) as info:
        preflight(cfg, twin_config(cfg))
    assert str(info.value) == f"contact.foot_mesh: {mesh}: mesh is not watertight (open edges)"
    assert not (tmp_path / "runs.db").exists()
