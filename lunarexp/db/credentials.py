"""Database passwords kept out of every record a run leaves.

A password written into a database URL on the command line (``db.url=`` of ``lunarexp``,
``--db`` of the other tools) would be copied into the run's ``runs.config`` row, the Hydra
run folder's ``.hydra/*.yaml``, SLURM job files and logs. Each command therefore takes the
password out of its arguments before anything reads them and hands it to libpq the way
PostgreSQL users expect, through ``PGPASSWORD`` (which child processes and SLURM jobs
inherit); libpq also reads ``~/.pgpass`` and service files, so the password may equally
live there and never appear on a command line. What is stored is the URL without it.
A URL in a config *file* is not rewritten: keep passwords out of config files.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError

PASSWORD_ENV = "PGPASSWORD"
"""The environment variable libpq reads a password from."""

_URL_ARGS = ("db.url=", "--db=")


def split_password(url: str) -> tuple[str, str | None]:
    """``url`` without its password, and the password (None when it has none or does not
    parse as a URL)."""
    try:
        parsed = make_url(url)
    except (ArgumentError, ValueError):
        return url, None
    if parsed.password is None:
        return url, None
    # URL.set() reads None as "unchanged"; the named tuple's own _replace clears the field.
    bare = parsed._replace(password=None).render_as_string(hide_password=False)
    return bare, str(parsed.password)


def _take(url: str) -> str:
    bare, password = split_password(url)
    if password is not None:
        os.environ[PASSWORD_ENV] = password
    return bare


def move_passwords_to_env(argv: Sequence[str]) -> list[str]:
    """``argv`` with the password of every database URL argument (``db.url=URL``,
    ``--db URL``, ``--db=URL``) removed and put into ``PGPASSWORD`` for this process and
    its children."""
    out = list(argv)
    for i, arg in enumerate(out):
        for prefix in _URL_ARGS:
            if arg.startswith(prefix):
                out[i] = prefix + _take(arg[len(prefix) :])
        if arg == "--db" and i + 1 < len(out):
            out[i + 1] = _take(out[i + 1])
    return out


def without_url_password(config: dict[str, Any]) -> dict[str, Any]:
    """A plain config with ``db.url``'s password removed (a copy where there was one): the
    last guard before a config is stored."""
    db = config.get("db")
    if not isinstance(db, dict) or not isinstance(db.get("url"), str):
        return config
    bare, password = split_password(db["url"])
    if password is None:
        return config
    return {**config, "db": {**db, "url": bare}}
