"""Where a database is, and where the artifacts of its runs go.

A SQLite URL names a file (a relative path is taken from the working directory); a
server URL (PostgreSQL) names a database on a host. Run ids start at 1 in every
database, so the run folders of two databases must not share a parent:
:func:`artifact_root` gives each database its own folder under ``results_dir``,
``<results_dir>/runs/<name>-<8 hex digits>``, the name being the SQLite file's stem or
the server database's name and the digits a hash of where the database is.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import ArgumentError


def parse_url(url: str) -> URL:
    """SQLAlchemy's reading of ``url``; ``ValueError`` (its password masked) for one that
    does not parse."""
    try:
        return make_url(url)
    except (ArgumentError, ValueError) as exc:
        raise ValueError(f"not a database URL: {display_url(url)!r}") from exc


def display_url(url: str) -> str:
    """``url`` with its password masked (``***``), for messages; an unparsable URL with
    what looks like ``user:password@`` masked."""
    try:
        return make_url(url).render_as_string(hide_password=True)
    except (ArgumentError, ValueError):
        return re.sub(r"(://[^:/@]*:)[^@]*@", r"\1***@", url)


def sqlite_file(url: str) -> Path | None:
    """The file of a SQLite URL (``~`` expanded, relative to the working directory); None
    for an in-memory or ``file:`` URI database and for a server URL. ``ValueError`` for
    an unparsable URL."""
    parsed = parse_url(url)
    database = parsed.database
    if (
        parsed.get_backend_name() != "sqlite"
        or not database
        or database == ":memory:"
        or database.startswith("file:")
    ):
        return None
    return Path(database).expanduser()


def database_key(url: str) -> str:
    """The name of the database's artifact folder (module docstring): for SQLite, the
    file's stem and a hash of its absolute path; for a server, the database's name and a
    hash of backend, host, port and name (not user or driver: the same database reached
    as another user or through another driver keeps its folder)."""
    path = sqlite_file(url)
    if path is not None:
        name, where = path.stem, f"sqlite:{path.resolve()}"
    else:
        parsed = parse_url(url)
        backend = parsed.get_backend_name()
        name = "memory" if backend == "sqlite" else (parsed.database or backend)
        where = f"{backend}://{parsed.host or ''}:{parsed.port or ''}/{parsed.database or ''}"
    digest = hashlib.sha256(where.encode()).hexdigest()[:8]
    return f"{re.sub(r'[^A-Za-z0-9._-]', '_', name)}-{digest}"


def artifact_root(results_dir: str | Path, url: str) -> Path:
    """The folder of the run folders of the database at ``url``:
    ``<results_dir>/runs/<database_key(url)>``."""
    return Path(str(results_dir)) / "runs" / database_key(url)


def results_folder(url: str) -> Path | None:
    """The folder a tool given only ``--db url`` writes under: the SQLite file's folder;
    None for a server database (the tool then keeps the schema's ``results_dir``)."""
    path = sqlite_file(url)
    return None if path is None else path.parent
