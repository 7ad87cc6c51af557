"""``lunarexp-eval --db URL --run ID [overrides]``: evaluate a stored policy on any ground.

The policy of run ``ID`` in the database at ``URL`` walks the evaluation scenarios under
its run's own config with the overrides applied (``contact=soft``, ``contact.zeta=2e6``,
``eval.terrain_difficulty=0.5``, ``eval.friction=0.6``, ``scale.eval_traversals=10``;
:mod:`lunarexp.evaluate.cross`). Hydra's flags apply: ``-m contact=rigid,soft,soft_report``
evaluates the policy on each; ``--run 1,2,5`` evaluates several policies, one after the
other, in every job; ``force=true`` recomputes a completed evaluation.

Exit status: 0 done (or served from the database), 2 an expected error found before any
work (no such run, a run without a usable checkpoint, an override that changes what the
policy sees or that only training reads, a bad value, an unreachable database: one line;
``LUNAREXP_TRACEBACK=1`` adds the traceback), 130 interrupted by SIGINT (Ctrl-C) or SIGTERM
at any stage (one line naming the signal and the stage; the evaluation is recorded
interrupted and its rollouts deleted; run the command again). Any other error keeps its
traceback and marks the evaluation failed.
"""

from __future__ import annotations

import argparse
import os
import sys

import hydra
from omegaconf import DictConfig

from lunarexp.cli.database import announce, missing_record
from lunarexp.cli.main import exit_status
from lunarexp.config import CONF_DIR, ConfigError, finalize, quoted_override
from lunarexp.config.schema import DEFAULT_DB_URL
from lunarexp.db.credentials import move_passwords_to_env
from lunarexp.db.location import results_folder

# Every job of a sweep reads the database and run from here: launchers that start jobs in
# other processes (joblib, submitit) pass the environment on.
_ENV_DB, _ENV_RUN = "LUNAREXP_EVAL_DB", "LUNAREXP_EVAL_RUN"
_USAGE = (
    "usage: lunarexp-eval [--db URL] --run ID[,ID...] [overrides] (Hydra's -m, --cfg, --help apply)"
)


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig

    overrides = list(HydraConfig.get().overrides.task)
    engine = None
    try:
        with exit_status("lunarexp-eval", rerun="rerun the same command to evaluate again"):
            # Here, not at the top: the evaluation loads torch, MuJoCo and rsl-rl (seconds),
            # which --help, --cfg and Hydra's own errors do not need.
            from lunarexp.evaluate.cross import evaluate_stored_policy
            from lunarexp.preflight import open_database

            composed = finalize(cfg)
            engine = open_database(os.environ[_ENV_DB])
            for run_id in _run_ids(os.environ[_ENV_RUN]):
                evaluate_stored_policy(
                    engine,
                    run_id,
                    overrides,
                    composed=composed,
                    force=bool(composed.force),
                    progress=bool(composed.runtime.progress),
                )
    finally:
        if engine is not None:
            engine.dispose()


def _run_ids(text: str) -> list[int]:
    try:
        return [int(part) for part in text.split(",") if part.strip()]
    except ValueError as exc:
        raise ConfigError(f"--run {text}: expected a run id or ids, e.g. 3 or 1,2,5") from exc


def _beside_the_database(db: str, overrides: list[str]) -> list[str]:
    """``results_dir=<the SQLite file's folder>`` unless ``overrides`` set it: what the
    jobs write outside the database (Hydra's folder: their config and log) goes where
    ``--db`` is, not under the working directory's results/."""
    folder = results_folder(db)
    if folder is None or any(o.lstrip("+~").split("=", 1)[0] == "results_dir" for o in overrides):
        return []
    return [quoted_override("results_dir", str(folder))]


def main() -> None:
    """Entry point of ``lunarexp-eval``: ``--db`` and ``--run`` read here, the rest is
    Hydra's (exit status: module docstring)."""
    parser = argparse.ArgumentParser(prog="lunarexp-eval", add_help=False)
    parser.add_argument("--db")
    parser.add_argument("--run")
    known, rest = parser.parse_known_args(move_passwords_to_env(sys.argv[1:]))
    asks_hydra = any(
        a in ("--help", "-h", "--hydra-help", "--info", "--cfg", "-c") or a.startswith("--cfg")
        for a in rest
    )
    if "--help" in rest or "-h" in rest:
        # Hydra's --help would describe training (conf/config.yaml's help): this tool's own.
        print(
            f"{_USAGE}\n\n{__doc__.split(chr(10), 2)[2].strip()}\n\nOverrides are config "
            "keys and groups as for lunarexp (`lunarexp --help` lists the groups; "
            "`lunarexp-eval --db URL --run ID --cfg job [overrides]` prints the "
            "evaluation's config)."
        )
        sys.exit(0)
    if not asks_hydra:
        if known.run is None:
            print(f"lunarexp-eval: --run is required\n{_USAGE}", file=sys.stderr)
            sys.exit(2)
        known.db = known.db or DEFAULT_DB_URL
        problem = missing_record(known.db)
        if problem is not None:
            print(f"lunarexp-eval: {problem}", file=sys.stderr)
            sys.exit(2)
        announce("lunarexp-eval", known.db)
        os.environ[_ENV_DB], os.environ[_ENV_RUN] = known.db, known.run
        rest += _beside_the_database(known.db, rest)
    # Hydra's parser takes its overrides as one run of positionals: its -m must come
    # before them, wherever it was written.
    multirun = [a for a in rest if a in ("-m", "--multirun")]
    sys.argv = [sys.argv[0], *multirun, *(a for a in rest if a not in multirun)]
    _app()


if __name__ == "__main__":
    main()
