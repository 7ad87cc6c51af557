"""Export: a study's best weights as a reward preset, written under the study's results
folder (``<results_dir>/presets/reward/tuned_<study>.yaml``), never into the package's
conf/ (not even for a database in the repository's root, whose results folder is the root:
hence ``presets``, not ``conf``). ``lunarexp --config-dir <results_dir>/presets
reward=tuned_<study>`` composes it; copying it into conf/reward/ makes it a preset of the
repository."""

from __future__ import annotations

import time
from pathlib import Path

import yaml

from lunarexp import config
from lunarexp.db.location import display_url
from lunarexp.tune.settings import TuneError, TuneSettings
from lunarexp.tune.space import parse_space
from lunarexp.tune.study import SETUP_ATTR, best_trial, load_study, run_overrides


def export_best(db_url: str, study_name: str) -> Path:
    """Write the best trial's weights as ``<results_dir>/presets/reward/tuned_<study>.yaml``,
    ``results_dir`` being the one the study's runs write to; returns the file's path.

    The file is a whole reward group (name, weights, smoothing, kernel widths, scale_by_dt)
    taken from the reward group the trials composed (the space's base preset under the
    study's overrides), with the searched weights replaced; compose it with
    ``reward=tuned_<study>``.
    """
    study = load_study(db_url, study_name)
    setup = study.user_attrs.get(SETUP_ATTR)
    if setup is None:
        raise TuneError(f"study {study_name!r} was not created by lunarexp-tune")
    best = best_trial(study)
    space = parse_space(setup["space"], name=setup["space_name"])
    settings = TuneSettings(
        db_url=db_url,
        study=study_name,
        overrides=tuple(setup["overrides"]),
        soft_contact=setup["soft_contact"],
    )
    cfg = config.compose(run_overrides(settings, space))
    reward = config.to_container(cfg)["reward"]
    reward["name"] = f"tuned_{study_name}"
    reward["weights"] = {**reward["weights"], **space.weights(best.params)}

    a = best.user_attrs
    header = (
        f"# Reward weights tuned by lunarexp-tune: study {study_name!r}, trial {best.number}\n"
        f"# (score_rigid {a.get('score_rigid', float('nan')):.4f}, "
        f"score_soft {a.get('score_soft', float('nan')):.4f}; "
        f"runs {a.get('run_id_rigid')} and {a.get('run_id_soft')} in {display_url(db_url)}),\n"
        f"# searched over tune/{space.name}.yaml around reward={space.base}; "
        f"written {time.strftime('%Y-%m-%d %H:%M')}.\n"
        f"# Use: lunarexp --config-dir {export_dir(cfg)} reward=tuned_{study_name}\n"
    )
    path = export_dir(cfg) / "reward" / f"tuned_{study_name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(header + yaml.safe_dump(reward, sort_keys=False))
    return path


def export_dir(cfg) -> Path:
    """The config folder exported presets go to: ``<results_dir>/presets`` of the study's
    runs (``cfg``), absolute, to be named by ``lunarexp --config-dir``."""
    return (Path(str(cfg.results_dir)) / "presets").resolve()
