"""Training's physics rate (``physics.train_rate_fraction``): the training env steps at the
fraction of ``contact.physics_hz``, the same for both contact models; evaluation envs, and
the run's config, keep ``contact.physics_hz``."""

from __future__ import annotations

import pytest

from lunarexp.config import ConfigError, compose, config_hash
from lunarexp.envs import make_env, make_training_env

from .conftest import env_cfg


@pytest.mark.parametrize(("contact", "eval_hz"), [("rigid", 400), ("soft", 800)])
def test_the_training_env_runs_at_half_the_evaluation_rate(contact, eval_hz):
    cfg = env_cfg(f"contact={contact}", "terrain=flat", "physics.train_rate_fraction=0.5")
    train, evaluate = make_training_env(cfg, num_envs=1), make_env(cfg, num_envs=1)
    # 50 Hz control: a control step is physics_hz / 50 substeps of 1 / physics_hz each.
    assert (train.substeps, evaluate.substeps) == (eval_hz // 100, eval_hz // 50)
    assert train.model.opt.timestep == pytest.approx(2.0 / eval_hz)
    assert evaluate.model.opt.timestep == pytest.approx(1.0 / eval_hz)
    assert cfg.contact.physics_hz == eval_hz, "the run's config keeps the evaluation rate"
    assert train.control_dt == evaluate.control_dt == pytest.approx(0.02)


def test_the_default_trains_at_the_evaluation_rate_and_keeps_earlier_hashes():
    cfg = compose(["contact=rigid"])
    assert make_training_env(env_cfg("contact=rigid", "terrain=flat"), num_envs=1).substeps == 8
    same = compose(["contact=rigid", "physics.train_rate_fraction=1.0"])
    assert config_hash(same) == config_hash(cfg)
    assert config_hash(
        compose(["contact=rigid", "physics.train_rate_fraction=0.5"])
    ) != config_hash(cfg)


@pytest.mark.parametrize(
    ("fraction", "message"),
    [
        ("0", r"physics.train_rate_fraction = 0.0: must be in \(0, 1\]"),
        ("1.5", r"physics.train_rate_fraction = 1.5: must be in \(0, 1\]"),
        # 0.3 x 400 Hz = 120 Hz: 2.4 control steps' worth of substeps.
        ("0.3", r"trains at 120 Hz, not a whole multiple of env.control_hz = 50"),
    ],
)
def test_a_training_rate_that_is_no_whole_number_of_substeps_is_refused(fraction, message):
    with pytest.raises(ConfigError, match=message):
        compose(["contact=rigid", f"physics.train_rate_fraction={fraction}"])
