"""``lunarexp-report``: the report's tables (stdout and files) and figures from the record;
with ``--html``, also one self-contained page (``report.html``) with all of it. The views
``--published`` (our rigid-vs-soft differences beside the publication's tables),
``--matrix`` (the transfer matrix: every policy on every ground it was evaluated on) and
``--zeta`` (soil sensitivity) print and write only themselves.

A report shows one experiment family (the runs' configs less the seed and the contact
model; docs/report.md, "Experiments"): a selection of several is refused with one line
that names the ``--config`` filters selecting each.

Exit status: 0 success; 1 nothing to report (no rollouts, or none match the filters; for
``--published`` alone, runs at a scale not set beside the publication); 2 bad input
(arguments, filter, database URL or file, schema, a selection of several experiment
families).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from lunarexp.config.schema import DEFAULT_DB_URL
from lunarexp.db.credentials import move_passwords_to_env

EXIT_OK, EXIT_EMPTY, EXIT_BAD_INPUT = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lunarexp-report",
        description="Tables (traversal per scenario, gait, across seeds, outliers) and "
        "PNG figures from a lunarexp database; --html adds one page with all of "
        "it, run provenance and training curves included.",
    )
    parser.add_argument(
        "--db", default=DEFAULT_DB_URL, help=f"database URL (default {DEFAULT_DB_URL})"
    )
    parser.add_argument(
        "--format",
        choices=("markdown", "latex", "csv"),
        default="markdown",
        help="table format on stdout and in the files (default markdown)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="folder for the table files and PNGs (default: report/ beside a "
        "SQLite --db, e.g. results/report; results/report for a server)",
    )
    parser.add_argument(
        "--where",
        default=None,
        help="filter on runs/rollouts columns, "
        "e.g. \"seed < 3 AND scenario = 'slow'\" or "
        "\"study_name = 'tune' AND trial_number = 3\"",
    )
    parser.add_argument(
        "--config",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="keep the runs whose stored config has this value at this dotted "
        "key (KEY!=VALUE: has not), e.g. scale.name=quick, "
        "terrain.name=flat, contact.zeta=2.15e7 (repeatable; all must "
        "hold)",
    )
    parser.add_argument("--no-plots", action="store_true", help="write the tables only")
    parser.add_argument(
        "--html",
        action="store_true",
        help="also write --out/report.html: one self-contained page (figures "
        "embedded, no network needed) with provenance, tables, training "
        "curves and figures",
    )
    parser.add_argument(
        "--window",
        type=float,
        default=None,
        metavar="SECONDS",
        help="length of the trace figures' window of steady strides (default 4 s)",
    )
    parser.add_argument(
        "--videos",
        action="store_true",
        help="also render one clip per contact model and scenario into --out "
        "(replayed from checkpoints; needs an offscreen GL backend), "
        "with a still of each on the --html page",
    )
    parser.add_argument(
        "--rollout",
        type=int,
        action="append",
        metavar="ID",
        help="trace this rollout's traversal, next to the same scenario, seed and "
        "index under the other contact models (repeatable; default: per "
        "scenario the first traversal that no contact model fell in)",
    )
    parser.add_argument(
        "--published",
        action="store_true",
        help="print and write only the comparison with the publication's two "
        "traversal tables: per scenario and metric its rigid and soft "
        "means, ours with the 95 %% interval of our paired soft - rigid "
        "differences, and whether the signs agree (no figures)",
    )
    parser.add_argument(
        "--matrix",
        action="store_true",
        help="print and write only the transfer matrix: rows = ground trained "
        "on, columns = ground evaluated on (lunarexp-eval), falls, net "
        "tracking error, total energy and MCOT with 95 %% intervals over "
        "seeds and paired differences from home, and its heat maps",
    )
    parser.add_argument(
        "--zeta",
        action="store_true",
        help="print and write only the soil sensitivity: energy, MCOT, "
        "tracking error, falls and mean sinkage against the evaluation "
        "zeta, one line per policy, presets marked",
    )
    return parser


def _views(engine, flt, args) -> tuple[list, list]:
    """Tables and figures of the views asked for (``--published``, ``--matrix``,
    ``--zeta``); raises EmptyReport when the record has nothing for any of them."""
    from lunarexp.report import EmptyReport, build_report, published_tables
    from lunarexp.report.cross import cross_rollouts, transfer_report, zeta_report

    tables, figures = [], []
    if args.published:
        report = build_report(engine, flt, gait=False)
        refusal = report.selection.published_refusal
        if refusal is not None and not (args.matrix or args.zeta):
            raise EmptyReport(f"--published: {refusal}")
        if refusal is not None:
            print(f"lunarexp-report: --published: {refusal}", file=sys.stderr)
        tables += published_tables(report)
    if args.matrix or args.zeta:
        rollouts = cross_rollouts(engine, flt)
        for wanted, build in ((args.matrix, transfer_report), (args.zeta, zeta_report)):
            if wanted:
                view_tables, view_figures = build(rollouts, plots=not args.no_plots)
                tables += view_tables
                figures += view_figures
    if not tables:
        raise EmptyReport(
            "--published needs rollouts of rigid and of another contact, "
            "--matrix rollouts of completed evaluations, --zeta evaluations "
            "on granular ground"
        )
    return tables, figures


def _fail(message: str, code: int) -> int:
    print(f"lunarexp-report: {message}", file=sys.stderr)
    return code


def print_stdout(text_: str) -> None:
    """Print; a reader that stops early (``| head``) is not an error: the files are written."""
    try:
        print(text_)
        sys.stdout.flush()
    except BrokenPipeError:
        # Point stdout at /dev/null so the interpreter's final flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())


def _parse(argv: list[str] | None) -> argparse.Namespace:
    """The arguments; ``--out`` defaults to report/ beside a SQLite ``--db``, so that the
    report of a database lies with it (results/report for a server or a bad URL, which
    is refused next)."""
    args = _parser().parse_args(argv)
    if args.out is None:
        # Here, not at the top: the database package takes half a second --help does not need.
        from lunarexp.db.location import results_folder

        try:
            folder = results_folder(args.db)
        except ValueError:
            folder = None
        args.out = (folder or Path("results")) / "report"
    return args


def _open_record(db: str):
    """:func:`lunarexp.cli.database.open_record` for this command."""
    # Here, not at the top: the database package takes half a second --help does not need.
    from lunarexp.cli.database import open_record

    return open_record("lunarexp-report", db)


def _figures_and_page(engine, report, flt, args, stills) -> tuple[list, Path | None]:
    """The report's figures (of the runs of its experiment family, each labelled by its
    arm) and, with ``--html``, the page written to ``--out``."""
    from lunarexp.report.figures import DEFAULT_WINDOW_S, report_figures
    from lunarexp.report.runs import run_listing

    selection = report.selection
    with engine.connect() as conn:
        runs = run_listing(conn, run_ids=report.rollouts["run_id"].unique().tolist())
        runs["contact"] = runs["id"].map(selection.arms)
        figures = report_figures(
            conn,
            report.rollouts,
            runs,
            args.rollout,
            args.window or DEFAULT_WINDOW_S,
            selection.published_refusal,
        )
    page = None
    if args.html:
        from lunarexp.report.cross import cross_rollouts, transfer_report, zeta_report
        from lunarexp.report.html import PageInput, build_page

        # The page alone gets the cross-evaluation views (files: --matrix, --zeta).
        cross = cross_rollouts(engine, selection.filter)
        (matrix, matrix_figures), (zeta, zeta_figures) = (
            transfer_report(cross),
            zeta_report(cross),
        )
        page = args.out / "report.html"
        page.write_text(
            build_page(
                PageInput(
                    report,
                    runs,
                    [*figures, *matrix_figures, *zeta_figures],
                    db_url=args.db,
                    where=flt.description or None,
                    cross_tables=[*matrix, *zeta],
                    stills=stills,
                )
            ),
            encoding="utf-8",
        )
    return figures, page


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lunarexp-report``; returns the exit status (module docstring)."""
    args = _parse(move_passwords_to_env(sys.argv[1:] if argv is None else argv))
    # Imported here: the report's pandas and SciPy (seconds) are not needed for --help.
    from lunarexp.report import (
        EmptyReport,
        FilterError,
        MixedExperiments,
        build_report,
        parse_filter,
        render,
    )
    from lunarexp.report.tables import FILE_SUFFIXES

    if args.window is not None and not args.window > 0:
        return _fail(
            f"--window {args.window}: must be a positive number of seconds", EXIT_BAD_INPUT
        )
    try:
        flt = parse_filter(args.where, args.config)
    except FilterError as exc:
        return _fail(str(exc), EXIT_BAD_INPUT)
    engine = _open_record(args.db)
    if engine is None:
        return EXIT_BAD_INPUT
    try:
        if args.published or args.matrix or args.zeta:
            tables, figures = _views(engine, flt, args)
            report = None
        else:
            report = build_report(engine, flt)
            tables, figures = report.tables, []
        if args.rollout and report is not None:
            missing = sorted(set(args.rollout) - set(report.rollouts["rollout_id"]))
            if missing:
                return _fail(
                    f"--rollout {missing}: no such rollout among the selected ones", EXIT_BAD_INPUT
                )
        args.out.mkdir(parents=True, exist_ok=True)
        texts = []
        for table in tables:
            text_ = render(table, args.format)
            (args.out / f"{table.name}{FILE_SUFFIXES[args.format]}").write_text(text_)
            texts.append(
                f"# {table.name}: {table.title}\n{text_}" if args.format == "csv" else text_
            )
        clips, stills = [], []
        if args.videos:
            # Here only: rendering must pick its GL platform before MuJoCo first loads.
            from lunarexp.render.video import png_bytes, render_report_clips
            from lunarexp.report.html import Still

            clips = render_report_clips(engine, args.out)
            stills = [Still(c.label(), png_bytes(c.still), c.path.name) for c in clips]
        page = None
        if report is not None and (args.html or not args.no_plots):
            figures, page = _figures_and_page(engine, report, flt, args, stills)
        if not args.no_plots:
            for figure in figures:
                figure.save(args.out)
        pngs = 0 if args.no_plots else len(figures)
        print(
            f"lunarexp-report: {len(tables)} tables, {pngs} figures and "
            f"{len(clips)} videos in {args.out}"
            + (f"; page {page} with {len(figures)} figures" if page else ""),
            file=sys.stderr,
        )
        print_stdout("\n".join(texts))
    except EmptyReport as exc:
        return _fail(f"nothing to report: {exc} ({args.db})", EXIT_EMPTY)
    except MixedExperiments as exc:
        return _fail(str(exc), EXIT_BAD_INPUT)
    finally:
        engine.dispose()
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
