"""``lunarexp [overrides]``: one run (or a sweep with -m) of train + evaluate + store.

Hydra's own flags apply: ``--help``, ``--cfg job``, ``-m`` for multirun,
``hydra/launcher=joblib`` for parallel jobs on one machine. Each job's first line (stderr)
names its database and its artifacts folder; a SQLite ``db.url`` into a missing folder is
refused unless ``db.create_dirs=true`` (``lunarexp.preflight.check_database_folder``).

Exit status: 0 done (or served from the database), 2 an expected error found before any
work (a bad config value, a missing or broken file, an unreachable database, a cached
twin missing its checkpoint: one line naming the key or file; ``HYDRA_FULL_ERROR=1`` or
``LUNAREXP_TRACEBACK=1`` adds the traceback), 130 interrupted by SIGINT (Ctrl-C) or SIGTERM,
at any stage (compile, training, evaluation, writing): one line naming the signal and the
stage, the run recorded interrupted; resume by running the same command again. Any other
error keeps its traceback and marks the run failed.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager

import hydra
from omegaconf import DictConfig

from lunarexp.config import CONF_DIR, ConfigError, finalize, validate
from lunarexp.config.overrides import check_overrides, override_args
from lunarexp.db.credentials import move_passwords_to_env
from lunarexp.signals import as_interrupted, stop_signals_raise

_EXIT_INTERRUPTED = 130


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> None:
    with exit_status("lunarexp"):
        # Here, not at the top: the pipeline loads torch, MuJoCo and rsl-rl (seconds), which
        # --help, --cfg and Hydra's own errors do not need.
        from lunarexp.cli.database import announce_run_database

        composed = finalize(cfg)
        announce_run_database("lunarexp", composed)
        validate(composed)  # a bad value in about a second, before the imports below
        from lunarexp.pipeline import run_experiment

        run_experiment(composed)


@contextmanager
def exit_status(prog: str, rerun: str = "rerun the same command to resume") -> Iterator[None]:
    """The command-line apps' exit rule: a :class:`ConfigError` (InputError of
    lunarexp.preflight included) prints one line ``prog: message`` and exits with 2 (with
    its traceback where HYDRA_FULL_ERROR or LUNAREXP_TRACEBACK is set); SIGINT and SIGTERM
    (:mod:`lunarexp.signals`), wherever they come, print one line ``prog: interrupted
    by SIGINT during <stage>; <rerun>`` and exit with 130; anything else keeps its
    traceback."""
    try:
        with stop_signals_raise():
            yield
    except ConfigError as exc:
        if _want_traceback():
            raise
        print(f"{prog}: {exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt as exc:
        print(f"{prog}: {as_interrupted(exc)}; {rerun}", file=sys.stderr)
        sys.exit(_EXIT_INTERRUPTED)


def _want_traceback() -> bool:
    return any(
        os.environ.get(k, "") not in ("", "0") for k in ("HYDRA_FULL_ERROR", "LUNAREXP_TRACEBACK")
    )


def main() -> None:
    """Entry point of ``lunarexp``: Hydra's app, one run per job (exit status: module
    docstring). A database password on the command line is moved to PGPASSWORD
    (:mod:`lunarexp.db.credentials`); misspelt keys, groups and presets are refused first,
    in one line."""
    # Before Hydra reads the command line: it copies it into the run folder.
    sys.argv[1:] = move_passwords_to_env(sys.argv[1:])
    overrides = override_args(sys.argv[1:])
    if overrides is not None:
        with exit_status("lunarexp"):
            check_overrides(overrides, CONF_DIR)
    _app()


if __name__ == "__main__":
    main()
