"""Database passwords never reach a stored config: taken out of command lines into
PGPASSWORD, and stripped from a config before it is stored (lunarexp.db.credentials)."""

from __future__ import annotations

import pytest

from lunarexp.db.credentials import (
    PASSWORD_ENV,
    move_passwords_to_env,
    split_password,
    without_url_password,
)

URL = "postgresql+psycopg://alice:S3cret%40x@db.example:5432/lunarexp"
BARE = "postgresql+psycopg://alice@db.example:5432/lunarexp"


def test_a_url_splits_into_the_url_without_its_password_and_the_decoded_password():
    assert split_password(URL) == (BARE, "S3cret@x")
    assert split_password(BARE) == (BARE, None)
    assert split_password("sqlite:///results/lunarexp.db") == (
        "sqlite:///results/lunarexp.db",
        None,
    )
    assert split_password("not a url") == ("not a url", None)


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["contact=soft", f"db.url={URL}"], ["contact=soft", f"db.url={BARE}"]),
        (["--db", URL, "--run", "1"], ["--db", BARE, "--run", "1"]),
        ([f"--db={URL}"], [f"--db={BARE}"]),
    ],
)
def test_command_line_passwords_move_to_pgpassword(monkeypatch, argv, expected):
    monkeypatch.delenv(PASSWORD_ENV, raising=False)
    assert move_passwords_to_env(argv) == expected
    import os

    assert os.environ[PASSWORD_ENV] == "S3cret@x"


def test_a_command_line_without_passwords_is_left_alone(monkeypatch):
    monkeypatch.delenv(PASSWORD_ENV, raising=False)
    argv = ["--db", BARE, "seed=1", "db.url=sqlite:///x.db"]
    assert move_passwords_to_env(argv) == argv
    import os

    assert PASSWORD_ENV not in os.environ


def test_a_config_is_stored_without_the_password():
    config = {"seed": 1, "db": {"url": URL, "create_dirs": False}}
    stored = without_url_password(config)
    assert stored["db"] == {"url": BARE, "create_dirs": False}
    assert config["db"]["url"] == URL  # the caller's config is not changed
    assert without_url_password({"seed": 1}) == {"seed": 1}
