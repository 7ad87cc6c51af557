"""``lunarexp-tune``: search reward weights that converge under rigid and granular contact.

    lunarexp-tune --db sqlite:///results/lunarexp.db --study soil1 --trials 40 --workers 2 \\
        scale=smoke terrain=flat
    lunarexp-tune --db sqlite:///results/lunarexp.db --study soil1 --export
    lunarexp-tune --db sqlite:///results/lunarexp.db --study soil1 --table --csv trials.csv

Each trial trains a rigid run and its soft run (by transfer) with sampled weights and
scores both (lunarexp.tune). Running the same command again resumes the study and
adds ``--trials`` more. What it writes outside the database (but ``--csv``) goes under
the study's results folder: ``results_dir=`` among the overrides, else the SQLite
database's folder (results/ for a server URL); the runs' artifacts are in its runs/.
``--export`` writes the best weights to ``<results folder>/presets/reward/tuned_<study>.yaml``
(use them as ``lunarexp --config-dir <results folder>/presets reward=tuned_<study>``, or copy
the file into conf/reward/); ``--table`` prints every trial's weights, scores and
evaluation summary. ``--enqueue-base`` makes the composed weights themselves the study's
first trial. Trailing arguments are Hydra overrides applied to every run, as for
``lunarexp``; ``db.create_dirs=true`` lets it create a SQLite ``--db``'s missing folder.
"""

from __future__ import annotations

import argparse
import sys

import optuna
import pandas as pd
from hydra.errors import HydraException

from lunarexp.cli.database import announce, announce_run_database, missing_record
from lunarexp.config import ConfigError, compose
from lunarexp.db.credentials import move_passwords_to_env
from lunarexp.db.location import sqlite_file
from lunarexp.signals import RunInterrupted
from lunarexp.tune.export import export_best
from lunarexp.tune.settings import TuneError, TuneSettings
from lunarexp.tune.space import SpaceError
from lunarexp.tune.study import check_settings, load_study, run_overrides
from lunarexp.tune.table import trials_table
from lunarexp.tune.workers import best_line, run_study

_EXIT_USAGE = 2
_EXIT_INTERRUPTED = 130


def parser() -> argparse.ArgumentParser:
    """The ``lunarexp-tune`` argument parser, with the defaults of :class:`TuneSettings`."""
    d = TuneSettings(db_url="", study="")
    p = argparse.ArgumentParser(
        prog="lunarexp-tune",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument(
        "--db",
        required=True,
        metavar="URL",
        help="results database URL; the Optuna study is stored there too",
    )
    p.add_argument(
        "--study",
        required=True,
        metavar="NAME",
        help="study name (letters, digits, _ and -); the same name resumes it",
    )
    p.add_argument(
        "--trials",
        type=int,
        default=0,
        metavar="N",
        help="trials to run now (added to those the study has)",
    )
    p.add_argument(
        "--workers",
        type=int,
        default=1,
        metavar="K",
        help="worker processes sharing the storage (SQLite: a few, one machine)",
    )
    p.add_argument(
        "--space", default=d.space, help="search space: tune/<space>.yaml, or a path to a yaml file"
    )
    p.add_argument(
        "--soft-contact",
        default=d.soft_contact,
        metavar="PRESET",
        help="contact preset of the soft run (conf/contact/<preset>.yaml)",
    )
    p.add_argument(
        "--objective",
        choices=("training", "evaluation"),
        default=d.objective,
        help="score each run by its training curve's tail or by its evaluation "
        "traversals (1 - net tracking error, charged for falls and for "
        "traversals that do not step; docs/tuning.md)",
    )
    p.add_argument(
        "--multi-objective",
        action="store_true",
        help="maximise (score_rigid, score_soft) as a Pareto front, not their minimum (no pruning)",
    )
    p.add_argument(
        "--pruner",
        choices=("median", "none"),
        default=d.pruner,
        help="prune trials on the rigid run's running score",
    )
    p.add_argument(
        "--n-startup-trials",
        type=int,
        default=d.n_startup_trials,
        help="trials run to the end before the pruner may prune",
    )
    p.add_argument(
        "--n-warmup-steps",
        type=int,
        default=d.n_warmup_steps,
        help="iterations of a trial before it may be pruned",
    )
    p.add_argument(
        "--heartbeat-s",
        type=int,
        default=d.heartbeat_s,
        help="trial heartbeat period; a trial silent for 2x this is failed and re-queued",
    )
    p.add_argument(
        "--tail-fraction",
        type=float,
        default=d.tail_fraction,
        help="fraction of the last iterations a score averages over",
    )
    p.add_argument(
        "--fall-penalty",
        type=float,
        default=d.fall_penalty,
        help="score lost per fall per full-length episode (capped at one)",
    )
    p.add_argument(
        "--step-penalty",
        type=float,
        default=d.step_penalty,
        help="objective evaluation: score lost per share of traversals that do not "
        "step (duty > 0.75 or feet < 1 cm above the surface in swing)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        help="sampler seed (mixed with the worker index and the trials done)",
    )
    p.add_argument(
        "--enqueue-base",
        action="store_true",
        help="run the composed config's own weights (the space's base under the "
        "overrides) as the study's first trial, once per study",
    )
    p.add_argument(
        "--enqueue-trials-of",
        metavar="STUDY",
        default=None,
        help="queue the completed trials of another study of this database and "
        "setup: their runs are stored, so they are re-scored, not retrained",
    )
    p.add_argument(
        "--table",
        action="store_true",
        help="after the trials, print every trial: weights, scores, evaluation",
    )
    p.add_argument(
        "--csv",
        metavar="PATH",
        default=None,
        help="after the trials, write the same table as CSV to PATH",
    )
    p.add_argument(
        "--export",
        action="store_true",
        help="after the trials, write the best weights to <results folder>/presets/"
        "reward/tuned_<study>.yaml (the results folder: results_dir=, else "
        "the SQLite database's folder)",
    )
    p.add_argument("overrides", nargs="*", help="Hydra overrides for every run, e.g. scale=smoke")
    return p


def _say_database(settings: TuneSettings, writing: bool) -> None:
    """Say the database on stderr, first: for a study to run, after checking (or creating,
    with ``db.create_dirs=true`` among the overrides) its folder, with where the runs'
    artifacts go; to read a study, only an existing database (none is created)."""
    if not writing:
        problem = missing_record(settings.db_url)
        if problem is not None:
            raise TuneError(problem)
        announce("lunarexp-tune", settings.db_url)
        return
    try:
        sqlite_file(settings.db_url)
    except ValueError as exc:
        raise TuneError(f"--db: {exc}") from exc
    space = check_settings(settings)
    announce_run_database("lunarexp-tune", compose(run_overrides(settings, space)))


def main(argv: list[str] | None = None) -> None:
    """Entry point of ``lunarexp-tune``: run or resume the study and/or export its best weights;
    exits 2 on a bad setting, 130 when interrupted."""
    args = parser().parse_args(move_passwords_to_env(sys.argv[1:] if argv is None else argv))
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # the progress lines say it
    settings = TuneSettings(
        db_url=args.db,
        study=args.study,
        overrides=tuple(args.overrides),
        space=args.space,
        soft_contact=args.soft_contact,
        objective=args.objective,
        multi_objective=args.multi_objective,
        pruner=args.pruner,
        n_startup_trials=args.n_startup_trials,
        n_warmup_steps=args.n_warmup_steps,
        heartbeat_s=args.heartbeat_s,
        tail_fraction=args.tail_fraction,
        fall_penalty=args.fall_penalty,
        step_penalty=args.step_penalty,
        sampler_seed=args.seed,
        enqueue_base=args.enqueue_base,
        enqueue_trials_of=args.enqueue_trials_of,
    )
    try:
        only_reading = args.export or args.table or args.csv
        writing = args.trials > 0 or not only_reading
        _say_database(settings, writing)
        if writing:
            study = run_study(settings, args.trials, args.workers)
            print(
                f"[tune] study {args.study}: {len(study.trials)} trials; best: {best_line(study)}",
                flush=True,
            )
        if args.table or args.csv:
            table = trials_table(load_study(args.db, args.study))
            if args.table:
                with pd.option_context("display.width", 200, "display.max_columns", None):
                    print(
                        table.drop(columns=["error"]).to_string(
                            index=False, float_format="{:.4g}".format
                        )
                    )
            if args.csv:
                table.to_csv(args.csv, index=False)
                print(f"[tune] wrote {args.csv}", flush=True)
        if args.export:
            path = export_best(args.db, args.study)
            print(
                f"[tune] wrote {path}; use: lunarexp --config-dir {path.parents[1]} "
                f"reward=tuned_{args.study}",
                flush=True,
            )
    except (ConfigError, HydraException, SpaceError, TuneError) as exc:
        print(f"lunarexp-tune: {exc}", file=sys.stderr)
        sys.exit(_EXIT_USAGE)
    except (KeyboardInterrupt, RunInterrupted):
        print("lunarexp-tune: interrupted; run the same command to resume", file=sys.stderr)
        sys.exit(_EXIT_INTERRUPTED)


if __name__ == "__main__":
    main()
