"""A key's role is declared once, beside its schema field, and every rule reads it."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from lunarexp.config import compose, hashable_config, roles
from lunarexp.config.roles import field_default, keys_with, role
from lunarexp.config.schema import GRANULAR_ONLY_KEYS as _GRANULAR_ONLY_KEYS
from lunarexp.config.schema import HASH_OMITTED_AT_DEFAULT, RUN_IRRELEVANT_KEYS, Config
from lunarexp.config.schema import SOIL_SPEED_KEYS as _SOIL_SPEED_KEYS
from lunarexp.evaluate.cross import POLICY_INTERFACE, TRAINING_ONLY


@dataclass
class _Inner:
    plain: int = 1
    marked: float = field(default=2.0, metadata=role(roles.GRANULAR_ONLY, why="inner"))


@dataclass
class _Outer:
    a: int = 0
    section: _Inner = field(default_factory=_Inner)
    whole: _Inner = field(default_factory=_Inner, metadata=role(roles.TRAINING_ONLY, why="all"))


def test_keys_with_walks_sections_and_stops_at_a_marked_one():
    assert keys_with(_Outer, roles.GRANULAR_ONLY) == {
        "section.marked": "inner",
        "whole.marked": "inner",
    }
    assert keys_with(_Outer, roles.TRAINING_ONLY) == {"whole": "all"}
    assert field_default(_Outer, "section.marked") == 2.0


def test_an_unknown_role_is_refused():
    with pytest.raises(ValueError, match="unknown config role"):
        role("granular")
    with pytest.raises(ValueError, match="unknown config role"):
        keys_with(Config, "granular")


def test_the_rules_read_the_schema_declarations():
    # The keys each rule treats specially, as docs/fair-comparison.md and docs/usage.md name
    # them: where and how fast a run goes, what the policy sees, what only training reads,
    # what only a soil phase reads.
    assert set(RUN_IRRELEVANT_KEYS) == {"db", "force", "results_dir", "runtime", "defaults"}
    assert HASH_OMITTED_AT_DEFAULT == {
        "curriculum.soil_phase_on_rigid": False,
        "physics.train_rate_fraction": 1.0,
    }
    assert set(POLICY_INTERFACE) == {
        "robot",
        "env.control_hz",
        "env.action_scale",
        "env.policy_sees_base_linvel",
    }
    assert set(TRAINING_ONLY) == {"ppo", "reward", "curriculum", "physics.train_rate_fraction"}
    assert set(_GRANULAR_ONLY_KEYS) == {
        "curriculum.terrain_start_soft",
        "curriculum.soft_count",
        "curriculum.transfer_iteration",
        "scale.transfer_iteration",
        "scale.soft_iterations",
    }
    assert set(_SOIL_SPEED_KEYS) == {
        "env.cmd_speed_max_m_s",
        "env.cmd_speed_share",
        "env.cmd_speed_soil_only",
    }
    assert all(POLICY_INTERFACE.values()) and all(TRAINING_ONLY.values())


def test_hash_drops_unhashed_keys_and_defaulted_late_keys():
    kept = hashable_config(compose([]))
    for key in ("db", "force", "results_dir", "runtime"):
        assert key not in kept
    assert "train_rate_fraction" not in kept["physics"]
    assert "soil_phase_on_rigid" not in kept["curriculum"]
    half = hashable_config(compose(["physics.train_rate_fraction=0.5"]))
    assert half["physics"]["train_rate_fraction"] == 0.5
