"""Composition, presets, validation and the config hash.

Preset values are the ones the conf/ files derive in their comments (zeta for JSC-1A in
lunar gravity, 2.08e5 N/m^3; the report's published 2.15e7 N/m^3).
"""

from __future__ import annotations

import pytest
from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

from lunarexp.config import ConfigError, compose, config_hash


def test_defaults_compose_to_the_reports_rigid_setup():
    cfg = compose([])
    assert cfg.contact.kind.value == "rigid"
    assert cfg.contact.physics_hz == 400
    assert cfg.env.control_hz == 50
    assert cfg.env.gravity_m_s2 == 1.62
    assert cfg.robot.base_mass_kg == 4.5


def test_soft_preset_is_rft_at_800_hz_with_the_unit_consistent_zeta():
    cfg = compose(["contact=soft"])
    assert cfg.contact.kind.value == "rft"
    assert cfg.contact.physics_hz == 800
    # 0.488 x 1e6 x (1.62 / 9.81) x 1500 / 580 N/m^3 (docs/rft.md, "The soil presets' values")
    assert cfg.contact.zeta == pytest.approx(0.488e6 * (1.62 / 9.81) * 1500 / 580, rel=0.01)
    assert cfg.contact.zeta == pytest.approx(2.08e5, rel=1e-9)


def test_soft_report_preset_keeps_the_published_zeta():
    cfg = compose(["contact=soft_report"])
    assert cfg.contact.kind.value == "rft"
    assert cfg.contact.physics_hz == 800
    assert cfg.contact.zeta == pytest.approx(2.15e7, rel=1e-9)


def test_soft_agarwal_preset_takes_zeta_from_the_3d_rft_media_scale():
    cfg = compose(["contact=soft_agarwal"])
    assert (cfg.contact.kind.value, cfg.contact.physics_hz) == ("rft", 800)
    assert cfg.contact.soil_depth_m == compose(["contact=soft"]).contact.soil_depth_m
    # xi_n = rho g (894 mu^3 - 386 mu^2 + 89 mu), rho = 1500 kg/m^3, g = 1.62 m/s^2 and
    # mu = tan(37.5 deg) = 0.7673 (mu^2 = 0.5888, mu^3 = 0.4518):
    # 894 x 0.4518 - 386 x 0.5888 + 89 x 0.7673 = 403.9 - 227.3 + 68.3 = 244.9,
    # xi_n = 1500 x 1.62 x 244.9 = 2430 x 244.9 = 5.951e5 N/m^3.
    # zeta = 3D-RFT's vertical stress per depth on a horizontal face pushed straight down,
    # 0.87574 of xi_n (the published table, SI Table S3): 5.212e5 N/m^3.
    assert cfg.contact.zeta == pytest.approx(0.87574 * 2430 * 244.9, rel=1e-3)
    # Inside the estimate for friction angles 35-40 deg (mu 0.7002 -> 180.0, 0.8391 -> 331.1).
    assert 0.87574 * 2430 * 180.0 < cfg.contact.zeta < 0.87574 * 2430 * 331.1


@pytest.mark.parametrize(
    "override, key",
    [
        ("contact.zeta=-1.0", "contact.zeta"),
        ("contact.zeta=nan", "contact.zeta"),
        ("scale.num_envs=0", "scale.num_envs"),
        ("contact.physics_hz=410", "contact.physics_hz"),  # 410 / 50 = 8.2 substeps
        ("+reward.weights.bogus=1", "reward.weights.bogus"),
        ("contact.foot_mesh=/nonexistent/foot.stl", "contact.foot_mesh"),
        ("eval.friction=0", "eval.friction"),
        ("eval.friction=-0.3", "eval.friction"),
        ("eval.stance.touchdown_n=0.4", "eval.stance.touchdown_n"),  # below liftoff 0.55 N
        ("eval.stance.min_swing_s=-0.02", "eval.stance.min_swing_s"),
        ("eval.distance_window_s=-1", "eval.distance_window_s"),
    ],
)
def test_invalid_value_is_refused_naming_its_key(override, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        compose([override])


def test_evaluation_friction_defaults_to_the_reports_0_3_and_may_be_randomised():
    assert compose([]).eval.friction == 0.3
    assert compose(["eval.friction=null"]).eval.friction is None


def test_unknown_key_is_refused_by_hydra():
    with pytest.raises((HydraException, OmegaConfBaseException), match="bogus_key"):
        compose(["robot.bogus_key=1"])


def test_config_hash_is_stable_and_ignores_run_irrelevant_keys():
    base = config_hash(compose([]))
    assert config_hash(compose([])) == base
    for override in (
        "db.url=sqlite:///elsewhere.db",
        "runtime.sim_threads=1",
        "runtime.progress=false",
        "results_dir=/tmp/other_results",
    ):
        assert config_hash(compose([override])) == base, override


def test_config_hash_changes_with_the_seed():
    assert config_hash(compose(["seed=1"])) != config_hash(compose(["seed=0"]))


def test_an_integer_reward_parameter_hashes_as_its_float():
    # The same kernel width written as 3 or 3.0 is the same run (term parameters are
    # typed Any in the schema, so only finalize's coercion makes them one).
    as_int = compose(["scale=quick", "reward.params.lin_vel_progress.overshoot_slope=3"])
    assert as_int.reward.params.lin_vel_progress.overshoot_slope == 3.0
    assert isinstance(as_int.reward.params.lin_vel_progress.overshoot_slope, float)
    assert config_hash(as_int) == config_hash(compose(["scale=quick"]))
    other = compose(["scale=quick", "reward.params.lin_vel_progress.overshoot_slope=2"])
    assert config_hash(other) != config_hash(as_int)


def test_quick_composes_the_tuned_reward_whose_best_trial_is_quicks_own_weights():
    # conf/reward/tuned_quick.yaml is lunarexp-tune's export of study 'quick'
    # (docs/tuning.md); its best trial was the study's base, conf/reward/quick.yaml, so
    # the two differ in name only. A study that finds better weights changes this.
    from lunarexp.config import to_container

    tuned = to_container(compose(["scale=quick"]))["reward"]
    base = to_container(compose(["scale=quick", "reward=quick"]))["reward"]
    assert (tuned.pop("name"), base.pop("name")) == ("tuned_quick", "quick")
    assert tuned == base


def test_power_sampling_defaults_to_physics_and_refuses_other_readings():
    assert compose([]).eval.power_sampling.value == "physics"
    assert compose(["eval.power_sampling=step_end"]).eval.power_sampling.value == "step_end"
    with pytest.raises((HydraException, OmegaConfBaseException), match="power_sampling"):
        compose(["eval.power_sampling=hourly"])


def test_medium_is_quick_with_a_longer_soil_phase_and_the_reports_evaluation_sample():
    # docs/quick-preset.md, "medium": a medium rigid run's policy is the quick run's of the
    # same seed, which holds only while no key the rigid training reads differs; the soil
    # phase's length is a granular-only key.
    from omegaconf import OmegaConf

    from lunarexp.config.schema import GRANULAR_ONLY_KEYS as _GRANULAR_ONLY_KEYS

    medium = OmegaConf.to_container(compose(["scale=medium", "contact=soft"]))
    quick = OmegaConf.to_container(compose(["scale=quick", "contact=soft"]))
    assert {k for k in medium if medium[k] != quick[k]} == {"scale"}
    assert {k for k in medium["scale"] if medium["scale"][k] != quick["scale"][k]} == {
        "name",
        "eval_traversals",
        "soft_iterations",
    }
    assert "scale.soft_iterations" in _GRANULAR_ONLY_KEYS
    assert medium["scale"]["eval_traversals"] == 100
    assert (medium["scale"]["soft_iterations"], medium["scale"]["iterations"]) == (1200, 600)
