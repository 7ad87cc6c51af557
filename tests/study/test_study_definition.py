"""The rigid-vs-soil study's definition: its arms, seeds and grounds, and R_plus, the
budget-matched rigid control, as a rigid soil phase whose twin is R."""

from __future__ import annotations

import pytest

from lunarexp.config import ConfigError, compose, config_hash, hashable_config
from lunarexp.contact.model import trains_soil_phase
from lunarexp.pipeline import _needs_twin, twin_config
from lunarexp.preflight import check_schedule
from lunarexp.study.definition import evaluation_cells, load_study, plan, run_overrides
from lunarexp.study.effects import contrasts
from lunarexp.train.curriculum import schedule_from_config

RECIPE_SEEDS = {0, 1, 2, 3, 4}  # the seeds quick's recipe was chosen on (docs/ablations.md)


def test_the_study_lists_every_arm_with_fresh_seeds_and_the_evaluation_matrix():
    study = load_study()
    assert list(study.arms) == [
        "R",
        "R_plus",
        "S",
        "S_report",
        "rft3d",
        "R_nolinvel",
        "S_nolinvel",
        "S_noshaping",
    ]
    assert study.scale == "quick"
    assert len(study.seeds) >= 5 and not set(study.seeds) & RECIPE_SEEDS
    assert len(study.variant_seeds) == 3 and not set(study.variant_seeds) & RECIPE_SEEDS
    assert {a for a, arm in study.arms.items() if arm.variant} == {
        "R_nolinvel",
        "S_nolinvel",
        "S_noshaping",
    }
    assert study.traversals >= 20
    assert study.grounds == ["rigid", "soft", "soft_report"]
    assert study.evaluated_arms == ["R", "R_plus", "S", "S_report", "rft3d"]
    # 5 arms x 5 seeds x 3 grounds
    assert len(evaluation_cells(study)) == 75


def test_each_arm_composes_to_the_config_it_names():
    study = load_study(overrides=["seeds=[10]", "variant_seeds=[10]"])
    cfgs = {p.arm: p.cfg for p in plan(study)}
    assert {a: str(c.contact.name) for a, c in cfgs.items()} == {
        "R": "rigid",
        "R_plus": "rigid",
        "S": "soft",
        "S_report": "soft_report",
        "rft3d": "rft3d",
        "R_nolinvel": "rigid",
        "S_nolinvel": "soft",
        "S_noshaping": "soft",
    }
    assert all(
        c.scale.name == "quick" and c.scale.eval_traversals == 20 and c.seed == 10
        for c in cfgs.values()
    )
    # quick shows the policy the base velocity; the report's observation set does not
    assert cfgs["S"].env.policy_sees_base_linvel and cfgs["R"].env.policy_sees_base_linvel
    assert not cfgs["S_nolinvel"].env.policy_sees_base_linvel
    assert not cfgs["R_nolinvel"].env.policy_sees_base_linvel
    assert cfgs["S"].reward.weights["swing_foot_depth"] == -10.0
    assert cfgs["S_noshaping"].reward.weights["swing_foot_depth"] == 0.0
    assert cfgs["R_plus"].curriculum.soil_phase_on_rigid
    assert not cfgs["R"].curriculum.soil_phase_on_rigid


def test_study_overrides_select_arms_and_seeds_and_bad_names_are_refused():
    study = load_study(overrides=["seeds=[0,1]", "only_arms=[R,R_plus,S]", "scale=smoke"])
    assert [(p.arm, p.seed) for p in plan(study)] == [
        ("R", 0),
        ("R", 1),
        ("R_plus", 0),
        ("R_plus", 1),
        ("S", 0),
        ("S", 1),
    ]
    assert run_overrides(study, "S", 1) == [
        "scale=smoke",
        "scale.eval_traversals=20",
        "contact=soft",
        "seed=1",
    ]
    with pytest.raises(ConfigError, match="only_arms: no arm Q"):
        load_study(overrides=["only_arms=[R,Q]"])
    with pytest.raises(ConfigError, match="no .*nosuch.yaml"):
        load_study("nosuch")


@pytest.mark.parametrize("scale", ["smoke", "quick"])
def test_r_plus_is_the_soil_phase_on_rigid_ground_started_from_r(scale):
    r = compose([f"scale={scale}", "seed=10"])
    r_plus = compose([f"scale={scale}", "seed=10", "curriculum.soil_phase_on_rigid=true"])
    soft = compose([f"scale={scale}", "seed=10", "contact=soft"])
    assert config_hash(r_plus) != config_hash(r)
    assert config_hash(twin_config(r_plus)) == config_hash(r) == config_hash(twin_config(soft))
    assert _needs_twin(r_plus) and not _needs_twin(r)
    assert trains_soil_phase(r_plus) and not trains_soil_phase(r)
    # the soil phase's schedule: its count, its restarted curricula, terrain_start_soft
    assert schedule_from_config(r_plus) == schedule_from_config(soft)
    assert schedule_from_config(r_plus) != schedule_from_config(r)


def test_r_plus_draws_the_soil_phases_commands():
    from lunarexp.envs.quadruped_env import QuadrupedEnv

    base = ["scale=quick", "scale.num_envs=1", "runtime.sim_threads=1"]
    rigid = QuadrupedEnv(compose(base), num_envs=1)
    r_plus = QuadrupedEnv(compose([*base, "curriculum.soil_phase_on_rigid=true"]), num_envs=1)
    assert (rigid.command.speed_draw, r_plus.command.speed_draw) == (False, True)


def test_the_switch_leaves_earlier_hashes_alone_and_needs_rigid_contact_and_a_twin():
    cfg = compose(["scale=quick"])
    assert "soil_phase_on_rigid" not in hashable_config(cfg)["curriculum"]
    on = compose(["scale=quick", "curriculum.soil_phase_on_rigid=true"])
    assert hashable_config(on)["curriculum"]["soil_phase_on_rigid"] is True
    with pytest.raises(ConfigError, match="soil_phase_on_rigid: only with rigid contact"):
        check_schedule(compose(["contact=soft", "curriculum.soil_phase_on_rigid=true"]))
    with pytest.raises(ConfigError, match="soil_phase_on_rigid: .*transfer iteration > 0"):
        check_schedule(
            compose(["curriculum.soil_phase_on_rigid=true", "scale.transfer_iteration=0"])
        )


def test_the_study_defines_every_effect():
    by_effect: dict[str, list[str]] = {}
    for c in contrasts(load_study()):
        by_effect.setdefault(c.effect, []).append(c.text)
    assert by_effect["report"] == [
        "S@soft - R@rigid",
        "S_report@soft_report - R@rigid",
        "rft3d@rft3d - R@rigid",
        "S_nolinvel@soft - R_nolinvel@rigid",
        "S_noshaping@soft - R@rigid",
    ]
    assert len(by_effect["ground"]) == 10  # 5 evaluated arms x 2 soil grounds
    assert "S@soft_report - S@rigid" in by_effect["ground"]
    assert len(by_effect["policy"]) == 9  # S, S_report, rft3d against R_plus on 3 grounds
    assert "S@rigid - R_plus@rigid" in by_effect["policy"]
    assert by_effect["budget"] == ["R_plus@rigid - R@rigid"]
    assert "S@soft_report - S@soft" in by_effect["zeta"]
    assert "S_report@soft_report - S@soft" in by_effect["zeta"]
