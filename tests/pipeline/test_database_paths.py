"""Where the tools read and write (issue 37, findings 4 and 5): a SQLite db.url into a
folder that does not exist is refused unless asked for, two databases under one
results_dir never share a run folder, every command names its database in its first line
(stderr, stdout left to the data), a reader never creates a database, and the tools
given only ``--db`` write beside it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from lunarexp.cli import export as export_cli
from lunarexp.cli import report as report_cli
from lunarexp.cli import runs as runs_cli
from lunarexp.cli import video as video_cli
from lunarexp.cli import view as view_cli
from lunarexp.cli.database import run_database_url
from lunarexp.config import compose, config_hash, quoted_override, to_container
from lunarexp.db import RunRegistry, open_db
from lunarexp.pipeline import artifact_root
from lunarexp.preflight import InputError, preflight

BIN = Path(sys.executable).parent
TINY = [
    "scale.num_envs=4",
    "scale.eval_traversals=1",
    "scale.eval_duration_scale=0.02",
    "ppo.num_steps_per_env=4",
    "runtime.progress=false",
]


def _cfg(tmp_path, url, *overrides):
    return compose([f"db.url={url}", f"results_dir={tmp_path}/results", *TINY, *overrides])


def _empty_record(path: Path) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    url = f"sqlite:///{path}"
    open_db(url).dispose()
    return url


def test_a_sqlite_url_into_a_missing_folder_is_refused_naming_it(tmp_path):
    cfg = _cfg(tmp_path, f"sqlite:///{tmp_path}/typo/runs.db")
    with pytest.raises(
        InputError,
        match=r"db\.url=sqlite:///.*/typo/runs\.db: folder "
        r".*/typo does not exist.*db\.create_dirs=true",
    ):
        preflight(cfg)
    assert not (tmp_path / "typo").exists()
    assert not (tmp_path / "results").exists(), "refused before anything is created"


def test_db_create_dirs_creates_the_missing_folder(tmp_path):
    preflight(
        _cfg(tmp_path, f"sqlite:///{tmp_path}/new/deep/runs.db", "db.create_dirs=true")
    ).dispose()
    assert (tmp_path / "new" / "deep" / "runs.db").is_file()


def test_the_default_results_folder_is_created_for_a_first_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a fresh clone that lost results/
    preflight(compose(TINY)).dispose()
    assert (tmp_path / "results" / "lunarexp.db").is_file()


def test_the_first_runs_of_two_databases_under_one_results_dir_get_two_folders(tmp_path):
    dirs = []
    for folder in ("results", "new"):  # two files named lunarexp.db
        (tmp_path / folder).mkdir(exist_ok=True)
        cfg = _cfg(tmp_path, f"sqlite:///{tmp_path}/{folder}/lunarexp.db")
        engine = preflight(cfg)
        run = (
            RunRegistry(engine)
            .resolve(config_hash(cfg), to_container(cfg), "rigid", 0, False, artifact_root(cfg))
            .record
        )
        engine.dispose()
        assert run.id == 1
        dirs.append(Path(run.artifact_dir))
    assert dirs[0] != dirs[1] and all(d.is_dir() for d in dirs)
    assert {d.parent.parent for d in dirs} == {tmp_path / "results" / "runs"}


def test_lunarexp_refuses_a_missing_database_folder_in_one_line(tmp_path):
    proc = subprocess.run(
        [
            BIN / "lunarexp",
            f"db.url=sqlite:///{tmp_path}/typo/x.db",
            f"results_dir={tmp_path}/results",
            *TINY,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith(f"lunarexp: db.url=sqlite:///{tmp_path}/typo/x.db: folder ")
    assert not (tmp_path / "typo").exists()


def test_lunarexp_names_its_database_and_artifacts_first(tmp_path):
    # A value preflight refuses: the line before the error says where the run would go.
    url = "postgresql+psycopg://me:secret@127.0.0.1:1/none"
    proc = subprocess.run(
        [
            BIN / "lunarexp",
            f"db.url={url}",
            f"results_dir={tmp_path}/r",
            *TINY,
            "contact=soft",
            "contact.zeta=-1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    first, error = proc.stderr.strip().splitlines()
    # The password left the command line for PGPASSWORD (lunarexp.db.credentials).
    assert first.startswith(
        "lunarexp: database postgresql+psycopg://me@127.0.0.1:1/none; "
        f"artifacts in {tmp_path}/r/runs/none-"
    )
    assert "contact.zeta" in error and "secret" not in proc.stderr


def test_the_database_of_a_lunarexp_command_line_is_found_for_its_report(tmp_path):
    assert (
        run_database_url([f"results_dir={tmp_path}", "seed=0,1", "scale=quick"])
        == f"sqlite:///{tmp_path}/lunarexp.db"
    )
    with pytest.raises(ValueError, match="a sweep over the database"):
        run_database_url([f"results_dir={tmp_path}/a,{tmp_path}/b"])


def test_quoted_overrides_keep_a_path_with_commas_and_quotes_whole(tmp_path):
    odd = str(tmp_path / "a,b c'd")
    assert compose([quoted_override("results_dir", odd)]).results_dir == odd


def test_runs_says_its_database_on_stderr_and_keeps_stdout_json(tmp_path, capsys):
    url = _empty_record(tmp_path / "db" / "lunarexp.db")
    assert runs_cli.main(["--db", url, "--format", "json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out) == {"runs": []}
    assert err.splitlines()[0] == f"lunarexp-runs: database {url}"


def test_a_reader_names_a_server_database_without_its_password(capsys, monkeypatch):
    monkeypatch.setenv("PGPASSWORD", "")  # restored (unset) after the test
    url = "postgresql+psycopg://me:secret@127.0.0.1:1/none"
    assert runs_cli.main(["--db", url]) == 2
    err = capsys.readouterr().err
    assert "me@127.0.0.1" in err and "secret" not in err


def test_report_says_its_database_first_and_writes_beside_it(tmp_path, capsys):
    url = _empty_record(tmp_path / "db" / "lunarexp.db")
    assert report_cli.main(["--db", url, "--no-plots"]) == 1  # nothing to report
    assert capsys.readouterr().err.splitlines()[0] == f"lunarexp-report: database {url}"
    assert report_cli._parse(["--db", url]).out == tmp_path / "db" / "report"
    assert report_cli._parse(["--db", "postgresql://h/db"]).out == Path("results/report")


@pytest.mark.parametrize("tool", ["runs", "report", "export", "video", "view"])
def test_a_reader_refuses_a_missing_database_file_and_creates_none(
    tool, tmp_path, capsys, monkeypatch
):
    missing = tmp_path / "typo" / "lunarexp.db"
    db = ["--db", f"sqlite:///{missing}"]
    monkeypatch.setenv("DISPLAY", ":0")  # past lunarexp-view's display check
    monkeypatch.setattr("lunarexp.render.renderer.select_gl_backend", lambda: "egl")
    main, argv = {
        "runs": (runs_cli.main, db),
        "report": (report_cli.main, db),
        "export": (export_cli.main, [*db, "--run", "1", "--format", "onnx"]),
        "video": (video_cli.main, [*db, "--run", "1"]),
        "view": (view_cli.main, [*db, "--run", "1"]),
    }[tool]
    assert main(argv) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "no database file" in line and not missing.parent.exists()


def test_eval_refuses_a_missing_database_file_in_one_line(tmp_path):
    missing = tmp_path / "lunarexp.db"
    proc = subprocess.run(
        [BIN / "lunarexp-eval", "--db", f"sqlite:///{missing}", "--run", "1"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 2, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("lunarexp-eval: no database file") and not missing.exists()


def test_eval_says_its_database_first_and_writes_beside_it(tmp_path):
    url = _empty_record(tmp_path / "db" / "lunarexp.db")
    (tmp_path / "cwd").mkdir()
    proc = subprocess.run(
        [BIN / "lunarexp-eval", "--db", url, "--run", "1"],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path / "cwd",
    )
    assert proc.returncode == 2, proc.stderr  # the database has no run 1
    assert proc.stderr.splitlines()[0] == f"lunarexp-eval: database {url}"
    assert (tmp_path / "db" / "hydra").is_dir(), "Hydra's folder beside the database"
    assert not (tmp_path / "cwd" / "results").exists()


@pytest.mark.slow
def test_a_second_database_beside_the_first_keeps_the_first_ones_run_1(tmp_path):
    # The sequence: a database, then db.url into a new folder (asked for), one
    # results_dir: run 1 of each, each in a folder of its own.
    (tmp_path / "results").mkdir()
    lines = []
    for folder, extra in (("results", []), ("new", ["db.create_dirs=true"])):
        url = f"sqlite:///{tmp_path}/{folder}/lunarexp.db"
        proc = subprocess.run(
            [
                BIN / "lunarexp",
                f"db.url={url}",
                f"results_dir={tmp_path}/results",
                *TINY,
                "scale.iterations=1",
                *extra,
            ],
            capture_output=True,
            text=True,
            timeout=240,
        )
        assert proc.returncode == 0, proc.stderr
        lines.append(proc.stderr.splitlines()[0])
        assert lines[-1].startswith(
            f"lunarexp: database {url}; new file; artifacts in {tmp_path}/results/runs/lunarexp-"
        )
    checkpoints = sorted((tmp_path / "results" / "runs").glob("*/run_00001_*/checkpoints/*.pt"))
    assert len({c.parents[2] for c in checkpoints}) == 2, checkpoints


def test_a_reader_leaves_an_empty_file_as_it_found_it(tmp_path, capsys):
    empty = tmp_path / "empty.db"
    empty.touch()
    assert runs_cli.main(["--db", f"sqlite:///{empty}"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"lunarexp-runs: database file '{empty}' is empty: no lunarexp record to read"
    )
    assert empty.stat().st_size == 0


def test_every_reader_defaults_to_the_database_lunarexp_writes(tmp_path, monkeypatch):
    # One default across the tools: a reader given no --db reads the default db.url.
    from lunarexp.config import compose

    monkeypatch.chdir(tmp_path)
    assert compose([]).db.url == "sqlite:///results/lunarexp.db"
    assert runs_cli.main([]) == 2  # nothing there yet: refused, not created
    assert not (tmp_path / "results").exists()
