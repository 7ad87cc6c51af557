"""``lunarexp-report``: the report's tables (stdout and files) and figures from the record.

Exit status: 0 success; 1 nothing to report (no rollouts, or none match ``--where``);
2 bad input (arguments, filter, database URL or file, schema).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError, SQLAlchemyError

EXIT_OK, EXIT_EMPTY, EXIT_BAD_INPUT = 0, 1, 2
DEFAULT_DB = "sqlite:///results/lunarexp.db"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lunarexp-report",
        description="Tables (traversal per scenario, gait, across seeds, outliers) and "
                    "PNG figures from a lunarexp database.",
    )
    parser.add_argument("--db", default=DEFAULT_DB, help=f"database URL (default {DEFAULT_DB})")
    parser.add_argument("--format", choices=("markdown", "latex", "csv"), default="markdown",
                        help="table format on stdout and in the files (default markdown)")
    parser.add_argument("--out", type=Path, default=Path("results/report"),
                        help="folder for the table files and PNGs (default results/report)")
    parser.add_argument("--where", default=None,
                        help="filter on runs/rollouts columns, e.g. \"seed < 3 AND scenario = 'slow'\"")
    parser.add_argument("--no-plots", action="store_true", help="write the tables only")
    parser.add_argument("--videos", action="store_true",
                        help="also render one clip per contact model and scenario into --out "
                             "(replayed from checkpoints; needs an offscreen GL backend)")
    parser.add_argument("--rollout", type=int, action="append", metavar="ID",
                        help="plot the traces of this rollout id (repeatable; default: the first "
                             "traversal of each contact model and scenario)")
    return parser


def _fail(message: str, code: int) -> int:
    print(f"lunarexp-report: {message}", file=sys.stderr)
    return code


def _print_stdout(text_: str) -> None:
    """Print; a reader that stops early (``| head``) is not an error: the files are written."""
    try:
        print(text_)
        sys.stdout.flush()
    except BrokenPipeError:
        # Point stdout at /dev/null so the interpreter's final flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)

    from lunarexp.db import SchemaError, open_db
    from lunarexp.report import EmptyReport, FilterError, build_report, parse_filter, render
    from lunarexp.report.tables import FILE_SUFFIXES

    try:
        flt = parse_filter(args.where)
    except FilterError as exc:
        return _fail(str(exc), EXIT_BAD_INPUT)
    try:
        url = make_url(args.db)
    except ArgumentError:
        return _fail(f"not a database URL: {args.db!r}", EXIT_BAD_INPUT)
    # A report reads a record; it must not create an empty SQLite file where none was.
    if url.get_backend_name() == "sqlite" and url.database not in (None, "", ":memory:"):
        if not Path(url.database).expanduser().is_file():
            return _fail(f"no database file {url.database!r} (from --db {args.db})", EXIT_BAD_INPUT)
    try:
        engine = open_db(args.db)
    except (ValueError, SchemaError, SQLAlchemyError) as exc:
        return _fail(f"cannot open {args.db}: {exc}", EXIT_BAD_INPUT)
    try:
        report = build_report(engine, flt)
        if args.rollout:
            missing = sorted(set(args.rollout) - set(report.rollouts["rollout_id"]))
            if missing:
                return _fail(f"--rollout {missing}: no such rollout among the selected ones", EXIT_BAD_INPUT)
        args.out.mkdir(parents=True, exist_ok=True)
        texts = []
        for table in report.tables:
            text_ = render(table, args.format)
            (args.out / f"{table.name}{FILE_SUFFIXES[args.format]}").write_text(text_)
            texts.append(f"# {table.name}: {table.title}\n{text_}" if args.format == "csv" else text_)
        written = []
        if not args.no_plots:
            from lunarexp.report.figures import write_figures

            with engine.connect() as conn:
                written = write_figures(conn, report.rollouts, args.out, args.rollout)
        clips = []
        if args.videos:
            from lunarexp.render.video import render_report_clips

            clips = render_report_clips(engine, args.out)
        print(f"lunarexp-report: {len(report.tables)} tables, {len(written)} figures and "
              f"{len(clips)} videos in {args.out}", file=sys.stderr)
        _print_stdout("\n".join(texts))
    except EmptyReport as exc:
        return _fail(f"nothing to report: {exc} ({args.db})", EXIT_EMPTY)
    finally:
        engine.dispose()
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
