"""``lunarexp [overrides]``: one run (or a sweep with -m) of train + evaluate + store.

Hydra's own flags apply: ``--help``, ``--cfg job``, ``-m`` for multirun,
``hydra/launcher=joblib`` for parallel jobs on one machine.
"""

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from lunarexp.config import CONF_DIR, ConfigError, finalize

_EXIT_INTERRUPTED = 130


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def _app(cfg: DictConfig) -> None:
    from lunarexp.pipeline import run_experiment
    from lunarexp.train.signals import RunInterrupted

    try:
        cfg = finalize(cfg)
        run_experiment(cfg)
    except ConfigError as exc:
        print(f"lunarexp: {exc}", file=sys.stderr)
        sys.exit(2)
    except RunInterrupted:
        sys.exit(_EXIT_INTERRUPTED)


def main() -> None:
    _app()


if __name__ == "__main__":
    main()
