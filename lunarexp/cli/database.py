"""The database a command uses: said on stderr as each command's first line, opened for
the commands that only read it, and found from ``lunarexp`` overrides.

Every command says which database it uses before it works on it (``prog: database URL``,
its password masked), on stderr so that a command whose stdout is data (a CSV, JSON)
keeps stdout clean. A command that reads a record refuses a SQLite file that does not
exist rather than leave an empty database behind; one that writes (``lunarexp``,
``lunarexp-tune``) goes through :func:`lunarexp.preflight.check_database_folder` first.

``python -m lunarexp.cli.database [overrides]`` prints the ``db.url`` that ``lunarexp``
with those overrides writes to (for scripts that report what they trained, e.g.
scripts/main.sh); sweeps over other keys are ignored, a sweep over the database refused.
"""

from __future__ import annotations

import sys

from sqlalchemy import Engine
from sqlalchemy.exc import SQLAlchemyError

from lunarexp.db import SchemaError, open_db
from lunarexp.db.location import artifact_root, display_url, sqlite_file

#: Override keys that decide where ``lunarexp`` writes its database.
_DATABASE_KEYS = ("db", "db.url", "results_dir")


def announce(prog: str, url: str, *notes: str) -> None:
    """Print ``prog: database URL[; note]...`` to stderr, the URL's password masked."""
    print("; ".join((f"{prog}: database {display_url(url)}", *notes)), file=sys.stderr, flush=True)


def announce_run_database(prog: str, cfg) -> None:
    """For a command that trains into ``cfg``'s database: check (or create) its folder
    (:func:`lunarexp.preflight.check_database_folder`: an :class:`InputError`), then say
    the database, whether it is a new file, and where the runs' artifacts go."""
    from lunarexp.preflight import check_database_folder  # lazily: it loads the domain

    check_database_folder(cfg.db)
    url = str(cfg.db.url)
    path = sqlite_file(url)
    new = ("new file",) if path is not None and not path.exists() else ()
    announce(prog, url, *new, f"artifacts in {artifact_root(cfg.results_dir, url)}")


def missing_record(db: str) -> str | None:
    """Why ``db`` names no record to read (a bad URL, no such SQLite file, an empty file
    that opening would turn into an empty database), or None."""
    try:
        path = sqlite_file(db)
    except ValueError as exc:
        return str(exc)
    if path is not None and not path.is_file():
        return f"no database file {str(path)!r} (from --db {display_url(db)})"
    if path is not None and path.stat().st_size == 0:
        return f"database file {str(path)!r} is empty: no lunarexp record to read"
    return None


def open_record(prog: str, db: str) -> Engine | None:
    """The engine of the existing record at ``db``, said on stderr; or None after one line
    ``prog: why`` for a bad URL, a missing SQLite file (never created: a reader must not
    leave an empty database behind) or a database that cannot be opened."""
    problem = missing_record(db)
    if problem is None:
        try:
            engine = open_db(db)
        except (ValueError, SchemaError, SQLAlchemyError) as exc:
            problem = f"cannot open {display_url(db)}: {_first_line(exc)}"
    if problem is not None:
        print(f"{prog}: {problem}", file=sys.stderr)
        return None
    announce(prog, db)
    return engine


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def run_database_url(overrides: list[str]) -> str:
    """The ``db.url`` that ``lunarexp`` with ``overrides`` uses. A sweep (``a,b``) over a
    key other than the database's, which cannot move the database, is left out, and so
    are Hydra's own overrides. Raises ``ValueError`` for a sweep over the database
    (``db``, ``db.url``, ``results_dir``): which one to report is then the caller's choice."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from lunarexp.config import compose

    kept = []
    for override in OverridesParser.create().parse_overrides(list(overrides)):
        key = override.key_or_group
        if key == "hydra" or key.startswith(("hydra.", "hydra/")):
            continue
        if override.is_sweep_override():
            if key in _DATABASE_KEYS:
                raise ValueError(f"{override.input_line}: a sweep over the database")
            continue
        kept.append(override.input_line)
    return str(compose(kept, validate_config=False).db.url)


def main(argv: list[str] | None = None) -> int:
    """``python -m lunarexp.cli.database [overrides]``: print the database URL (module
    docstring); exit status 2 for overrides that do not compose or sweep the database."""
    from hydra.errors import HydraException

    try:
        url = run_database_url(sys.argv[1:] if argv is None else argv)
    except (ValueError, HydraException) as exc:
        print(f"lunarexp.cli.database: {str(exc).strip().splitlines()[0]}", file=sys.stderr)
        return 2
    print(url)
    return 0


if __name__ == "__main__":
    sys.exit(main())
