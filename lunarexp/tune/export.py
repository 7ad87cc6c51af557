"""Export: a study's best weights as a reward preset (``conf/reward/tuned_<study>.yaml``)."""

from __future__ import annotations

import time
from pathlib import Path

import yaml
from sqlalchemy.engine import make_url

from lunarexp import config
from lunarexp.tune.settings import TuneError, TuneSettings
from lunarexp.tune.space import parse_space
from lunarexp.tune.study import SETUP_ATTR, best_trial, load_study, run_overrides


def export_best(db_url: str, study_name: str, conf_dir: Path | None = None) -> Path:
    """Write the best trial's weights as ``conf/reward/tuned_<study>.yaml``.

    The file is a whole reward group (name, weights, smoothing, kernel widths, scale_by_dt)
    taken from the reward group the trials composed (the space's base preset under the
    study's overrides), with the searched weights replaced; compose it with
    ``reward=tuned_<study>``.
    """
    conf_dir = Path(conf_dir or config.CONF_DIR)
    study = load_study(db_url, study_name)
    setup = study.user_attrs.get(SETUP_ATTR)
    if setup is None:
        raise TuneError(f"study {study_name!r} was not created by lunarexp-tune")
    best = best_trial(study)
    space = parse_space(setup["space"], name=setup["space_name"], conf_dir=conf_dir)
    settings = TuneSettings(db_url=db_url, study=study_name, overrides=tuple(setup["overrides"]),
                            soft_contact=setup["soft_contact"])
    cfg = config.compose(run_overrides(settings, space))
    reward = config.to_container(cfg)["reward"]
    reward["name"] = f"tuned_{study_name}"
    reward["weights"] = {**reward["weights"], **space.weights(best.params)}

    a = best.user_attrs
    header = (
        f"# Reward weights tuned by lunarexp-tune: study {study_name!r}, trial {best.number}\n"
        f"# (score_rigid {a.get('score_rigid', float('nan')):.4f}, "
        f"score_soft {a.get('score_soft', float('nan')):.4f}; "
        f"runs {a.get('run_id_rigid')} and {a.get('run_id_soft')} in {_safe_url(db_url)}),\n"
        f"# searched over conf/tune/{space.name}.yaml around reward={space.base}; "
        f"written {time.strftime('%Y-%m-%d %H:%M')}.\n"
        f"# Use: lunarexp reward=tuned_{study_name}\n")
    path = conf_dir / "reward" / f"tuned_{study_name}.yaml"
    path.write_text(header + yaml.safe_dump(reward, sort_keys=False))
    return path


def _safe_url(url: str) -> str:
    return make_url(url).render_as_string(hide_password=True)
