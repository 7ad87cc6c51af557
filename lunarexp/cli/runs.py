"""``lunarexp-runs``: list the runs of a lunarexp database.

    lunarexp-runs --db URL [--where "status = 'failed'"] [--config scale.name=quick]
                  [--format table|csv|json]

One row per run: id, contact, seed, status, iterations done / planned, wall time, parent
(the rigid twin of a soft run), study/trial, family and experiment (the report compares
the runs of one family: their configs less the seed and the contact model), created
(UTC) and, for a run that failed, the first line of its error. ``--where`` and
``--config`` are the report's filters (runs and rollouts columns, stored config keys; a
run without rollouts is listed unless the filter names a rollouts column).

Exit status: 0 listed (also when nothing matches: an empty table); 2 bad input (arguments,
filter, database URL or file, schema).
"""

from __future__ import annotations

import argparse
import json
import sys

import pandas as pd
from tabulate import tabulate

from lunarexp.cli.report import EXIT_BAD_INPUT, EXIT_OK, print_stdout
from lunarexp.config.schema import DEFAULT_DB_URL
from lunarexp.db.credentials import move_passwords_to_env


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lunarexp-runs",
        description=__doc__.split("\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=__doc__.split("\n", 2)[2],
    )
    parser.add_argument(
        "--db", default=DEFAULT_DB_URL, help=f"database URL (default {DEFAULT_DB_URL})"
    )
    parser.add_argument(
        "--where",
        default=None,
        help="filter on runs/rollouts columns, e.g. \"status = 'failed' OR seed > 2\"",
    )
    parser.add_argument(
        "--config",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="keep the runs whose stored config has this value at this dotted "
        "key (KEY!=VALUE: has not), e.g. scale.name=quick (repeatable)",
    )
    parser.add_argument(
        "--format",
        choices=("table", "csv", "json"),
        default="table",
        help='terminal table (default), CSV or JSON ({"runs": [...]})',
    )
    return parser


def _fail(message: str, code: int) -> int:
    print(f"lunarexp-runs: {message}", file=sys.stderr)
    return code


def render_listing(runs: pd.DataFrame, fmt: str) -> str:
    """The run listing (:func:`lunarexp.report.runs.run_listing`) as a terminal table,
    CSV or JSON. JSON is keyed by what is listed (``{"runs": [...]}``), so a listing of
    evaluations can sit beside it once the record keeps them."""
    from lunarexp.report.runs import listing_display, listing_records  # lazily: see main

    if fmt == "json":
        return json.dumps({"runs": listing_records(runs)}, indent=2)
    display = listing_display(runs)
    if fmt == "csv":
        return display.to_csv(index=False).rstrip("\n")
    if display.empty:
        return "no runs"
    if not display["error"].astype(bool).any():
        display = display.drop(columns="error")
    return tabulate(
        display, headers="keys", tablefmt="simple", showindex=False, disable_numparse=True
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lunarexp-runs``; returns the exit status (module docstring)."""
    args = _parser().parse_args(move_passwords_to_env(sys.argv[1:] if argv is None else argv))
    # Here, not at the top: the report package loads SciPy and MuJoCo (seconds), which
    # --help and bad arguments do not need.
    from lunarexp.cli.database import open_record
    from lunarexp.report import FilterError, parse_filter
    from lunarexp.report.runs import run_listing

    try:
        flt = parse_filter(args.where, args.config)
    except FilterError as exc:
        return _fail(str(exc), EXIT_BAD_INPUT)
    engine = open_record("lunarexp-runs", args.db)
    if engine is None:
        return EXIT_BAD_INPUT
    try:
        with engine.connect() as conn:
            runs = run_listing(conn, flt)
    finally:
        engine.dispose()
    print_stdout(render_listing(runs, args.format))
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
