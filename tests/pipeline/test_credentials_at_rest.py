"""A database password given on the command line lands nowhere a run leaves things: not
in the database, the results folder (Hydra's run folder, checkpoints, logs), the report
or a command's output (lunarexp.db.credentials). Needs PostgreSQL (LUNAREXP_TEST_PG_URL)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

from lunarexp.db.credentials import split_password

pytestmark = pytest.mark.slow


def _run(args: list[str], env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", *args], capture_output=True, text=True, env=env, timeout=600
    )


def test_a_password_in_the_database_url_is_stored_nowhere(pg_url, tmp_path):
    password = make_url(pg_url).password
    if not password or password in "lunarexp sqlite results runs":
        pytest.skip("the test server's password is too common a word to search for")
    env = {k: v for k, v in os.environ.items() if k != "PGPASSWORD"}
    results = tmp_path / "results"
    outputs = [
        _run(
            [
                "lunarexp.cli.main",
                "contact=rigid",
                "scale=smoke",
                f"db.url={pg_url}",
                f"results_dir={results}",
                "runtime.progress=false",
            ],
            env,
        ),
        _run(["lunarexp.cli.runs", "--db", pg_url, "--format", "json"], env),
        _run(
            [
                "lunarexp.cli.report",
                "--db",
                pg_url,
                "--out",
                str(results / "report"),
                "--html",
                "--no-plots",
            ],
            env,
        ),
    ]
    for proc in outputs:
        assert proc.returncode == 0, proc.stderr
        assert password not in proc.stdout + proc.stderr
    files = [p for p in results.rglob("*") if p.is_file()]
    assert any(p.name == "config.yaml" for p in files)  # Hydra's run folder is there
    assert any(p.suffix == ".pt" for p in files)  # and the checkpoints
    leaked = [p for p in files if password.encode() in p.read_bytes()]
    assert leaked == []
    engine = create_engine(pg_url)
    try:
        with engine.connect() as conn:
            stored = (
                conn.execute(
                    text(
                        "SELECT config::text FROM runs UNION ALL SELECT eval_config::text "
                        "FROM evaluations"
                    )
                )
                .scalars()
                .all()
            )
    finally:
        engine.dispose()
    assert stored and not any(password in row for row in stored)
    assert split_password(pg_url)[0] in stored[0]  # the URL is kept, without its password
