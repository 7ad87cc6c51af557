"""``lunarexp-study STEP --db URL [--study NAME] [overrides]``: a controlled study, end to end.

Steps: ``train`` (every planned run), ``evaluate`` (every evaluation cell), ``effects``
(the tables, from whatever has finished), ``status`` (what is done), ``run`` (train,
evaluate, effects). Overrides are the study's keys in Hydra syntax (``seeds=[10,11]``,
``only_arms=[R,R_plus,S]``, ``traversals=5``; lunarexp/study/definition.py);
``--run-override KEY=VALUE`` (repeatable) adds a ``lunarexp`` override to every run
(``runtime.sim_threads=2``). The runs' artifacts go beside a SQLite ``--db`` unless a run
override sets ``results_dir``; the tables go to ``--out`` (default: ``study_<name>/``
beside a SQLite ``--db``).

Exit status: 0 done, 1 some run or evaluation failed (the others were done; run the step
again to retry), 2 a bad study, override or database (one line), 130 interrupted by
SIGINT or SIGTERM (run the step again to resume).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lunarexp.cli.database import announce_run_database, missing_record, open_record
from lunarexp.cli.main import exit_status
from lunarexp.config import ConfigError, quoted_override
from lunarexp.db.location import results_folder
from lunarexp.study.definition import DEFAULT_STUDY, STUDY_DIR, load_study, plan

STEPS = ("run", "train", "evaluate", "effects", "status")
_PROG = "lunarexp-study"


def _say(msg: str) -> None:
    print(f"[{_PROG}] {msg}", flush=True)


def parser() -> argparse.ArgumentParser:
    """The command line (module docstring)."""
    p = argparse.ArgumentParser(prog=_PROG, description=__doc__.splitlines()[0])
    p.add_argument("step", choices=STEPS)
    p.add_argument("--db", required=True, help="database URL, e.g. sqlite:///results/study.db")
    p.add_argument(
        "--study",
        default=DEFAULT_STUDY,
        help=f"study definition in --study-dir (default {DEFAULT_STUDY})",
    )
    p.add_argument("--study-dir", type=Path, default=STUDY_DIR)
    p.add_argument("--out", type=Path, help="folder of the effects tables")
    p.add_argument("--html", action="store_true", help="also write study.html")
    p.add_argument(
        "--no-gait",
        action="store_true",
        help="leave out duty factor, stride and slip (no foot-sample pass)",
    )
    p.add_argument(
        "--run-override",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a lunarexp override for every run (repeatable)",
    )
    p.add_argument("overrides", nargs="*", help="study overrides, e.g. seeds=[10,11]")
    return p


def _location(db: str, run_overrides: list[str]) -> list[str]:
    """``db.url`` and, unless the run overrides set it, ``results_dir`` beside a SQLite
    database: the runs' run-irrelevant overrides."""
    extra = [quoted_override("db.url", db)]
    folder = results_folder(db)
    if folder is not None and not any(o.split("=", 1)[0] == "results_dir" for o in run_overrides):
        extra.append(quoted_override("results_dir", str(folder)))
    return extra


def _out_dir(args, name: str) -> Path:
    if args.out is not None:
        return args.out
    folder = results_folder(args.db)
    return (folder if folder is not None else Path("results")) / f"study_{name}"


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``lunarexp-study`` (exit status: module docstring)."""
    args = parser().parse_intermixed_args(sys.argv[1:] if argv is None else argv)
    problem = missing_record(args.db) if args.step in ("effects", "status") else None
    if problem is not None:  # before the plan's compositions (seconds)
        print(f"{_PROG}: {problem}", file=sys.stderr)
        sys.exit(2)
    failed = False
    with exit_status(_PROG, rerun="run the same step again to resume"):
        study = load_study(args.study, args.overrides, args.study_dir)
        study.run_overrides = [*study.run_overrides, *args.run_override]
        planned = plan(study, _location(args.db, study.run_overrides))
        if not planned:
            raise ConfigError(f"study {study.name}: no runs planned (only_arms, seeds)")
        _say(f"study {study.name}: {len(planned)} runs, scale {study.scale}")
        if args.step in ("run", "train", "evaluate"):
            failed = _work(args.step, study, planned)
        if args.step in ("run", "effects", "status"):
            failed = _tables(args, study, planned) or failed
    sys.exit(1 if failed else 0)


def _work(step: str, study, planned) -> bool:
    """Train and/or evaluate; True when something failed."""
    # Here, not at the top: training loads torch, MuJoCo and rsl-rl (seconds).
    from lunarexp.preflight import open_database
    from lunarexp.study.runner import evaluate, train

    announce_run_database(_PROG, planned[0].cfg)
    engine = open_database(str(planned[0].cfg.db.url))
    try:
        failures = []
        if step in ("run", "train"):
            failures += train(planned, engine, _say).failures
        if step in ("run", "evaluate"):
            failures += evaluate(study, planned, engine, _say).failures
    finally:
        engine.dispose()
    for failure in failures:
        _say(f"not done: {failure}")
    return bool(failures)


def _tables(args, study, planned) -> bool:
    """Write (effects, run) or print (status) the tables; False (nothing failed)."""
    from lunarexp.report.tables.formats import render
    from lunarexp.study.outputs import study_outputs, write_outputs
    from lunarexp.study.record import read_record, status_table

    engine = open_record(_PROG, args.db)
    if engine is None:  # said why on stderr
        raise SystemExit(2)
    try:
        if args.step == "status":
            print(render(status_table(study, read_record(engine, study, planned)), "markdown"))
            return False
        outputs = study_outputs(engine, study, planned, gait=not args.no_gait)
    finally:
        engine.dispose()
    print(render(outputs.status, "markdown"))
    for path in write_outputs(_out_dir(args, study.name), outputs, args.db, html=args.html):
        _say(f"wrote {path}")
    _say(outputs.table.notes[0])
    return False


if __name__ == "__main__":
    main()
