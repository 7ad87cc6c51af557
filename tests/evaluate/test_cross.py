"""The evaluation config of a stored policy: the run's config with overrides applied at
their keys, and the overrides refused because they change what the policy sees or does,
or only matter to training."""

from __future__ import annotations

import pytest

from lunarexp.config import compose, config_hash
from lunarexp.evaluate.cross import POLICY_INTERFACE, evaluation_config
from lunarexp.preflight import InputError


@pytest.fixture(scope="module")
def run_cfg():
    """A trained run's config: soft contact at a zeta of its own, the quick scale."""
    return compose(["contact=soft", "contact.zeta=3e5", "scale=quick", "seed=2"])


def test_no_overrides_give_the_runs_own_config(run_cfg):
    assert config_hash(evaluation_config(run_cfg, [])) == config_hash(run_cfg)


def test_a_group_override_brings_its_whole_preset_and_keeps_the_rest_of_the_run(run_cfg):
    ecfg = evaluation_config(run_cfg, ["contact=rigid"])
    assert ecfg.contact == compose(["contact=rigid"]).contact
    assert ecfg.scale == run_cfg.scale and ecfg.seed == 2 and ecfg.ppo == run_cfg.ppo


def test_a_value_override_changes_that_value_only(run_cfg):
    ecfg = evaluation_config(
        run_cfg, ["contact.zeta=2e6", "eval.friction=0.6", "scale.eval_traversals=3"]
    )
    assert (ecfg.contact.zeta, ecfg.eval.friction, ecfg.scale.eval_traversals) == (2e6, 0.6, 3)
    assert ecfg.contact.name == "soft" and ecfg.scale.iterations == run_cfg.scale.iterations


def test_run_irrelevant_overrides_leave_the_hash_alone(run_cfg):
    ecfg = evaluation_config(run_cfg, ["runtime.progress=false", "force=true"])
    assert config_hash(ecfg) == config_hash(run_cfg)


@pytest.mark.parametrize(
    "override, key",
    [
        ("robot.thigh_m=0.26", "robot.thigh_m"),
        ("robot.kp_nm_rad=60", "robot.kp_nm_rad"),
        ("robot.default_q=[0.0,0.5,-1.8]", "robot.default_q"),
        ("env.control_hz=100", "env.control_hz"),
        ("env.action_scale=0.5", "env.action_scale"),
        ("env.policy_sees_base_linvel=false", "env.policy_sees_base_linvel"),
    ],
)
def test_an_override_of_the_policys_interface_is_refused_naming_the_key(run_cfg, override, key):
    assert key.split(".")[0] in POLICY_INTERFACE or key in POLICY_INTERFACE
    with pytest.raises(InputError, match=rf"^{key}=.*an evaluation may not change"):
        evaluation_config(run_cfg, [override])


def test_the_same_robot_preset_is_not_a_change(run_cfg):
    evaluation_config(run_cfg, ["robot=magnecko_like"])


@pytest.mark.parametrize(
    "override",
    [
        "ppo.learning_rate=1e-3",
        "reward.weights.lin_vel_z=-2",
        "reward.weights.gait_phase=0",
        "curriculum.soft_count=from_zero",
        "physics.train_rate_fraction=0.5",
    ],
)
def test_a_training_only_override_is_refused(run_cfg, override):
    with pytest.raises(InputError, match="an evaluation keeps the run's"):
        evaluation_config(run_cfg, [override])


def test_refusing_a_reward_override_names_the_gait_clock_it_would_change(run_cfg):
    with pytest.raises(InputError, match="gait clock .* part of what the policy observes"):
        evaluation_config(run_cfg, ["reward.weights.gait_phase=0"])


def test_adding_or_deleting_a_key_is_refused(run_cfg):
    with pytest.raises(InputError, match="does not add or delete"):
        evaluation_config(run_cfg, ["+eval.extra=1"])


def test_an_invalid_value_is_refused_as_for_a_run(run_cfg):
    from lunarexp.config import ConfigError

    with pytest.raises(ConfigError, match="contact.zeta"):
        evaluation_config(run_cfg, ["contact.zeta=-5"])


def test_a_physics_group_override_keeps_the_rate_the_policy_trained_at():
    trained = compose(["contact=rigid", "physics.train_rate_fraction=0.5"])
    ecfg = evaluation_config(trained, ["physics=report"])
    assert ecfg.physics.name == "report"
    assert ecfg.physics.train_rate_fraction == 0.5
