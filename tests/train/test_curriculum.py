"""Curricula in a run's own iteration count, for both readings of the soft transfer.

Expected numbers are the report's (2000 iterations; transfer at 800; smoothing off for
200, ramped over 50; Perlin terrain from 1000 rigid / 1100 soft) at the paper scale.
"""

from __future__ import annotations

import pytest

from lunarexp.config import compose
from lunarexp.train.curriculum import reward_factor, schedule_from_config, terrain_difficulty


def _schedule(*overrides: str):
    return schedule_from_config(compose(["scale=paper", "terrain=perlin_gentle", *overrides]))


def test_rigid_run_counts_from_zero_with_terrain_from_1000():
    s = _schedule("contact=rigid")
    assert (s.start_iteration, s.total_iterations, s.terrain_start) == (0, 2000, 1000)
    assert s.transfer_iteration == 800  # the twin checkpoints here for its soft runs


def test_default_soft_run_continues_the_twins_count_with_1200_iterations_of_its_own():
    s = _schedule("contact=soft")
    # 2000 - 800 = 1200 soft iterations; terrain at 1100 of the shared count = the 300th
    # soft iteration; smoothing (on since 250 of the twin's count) stays fully on.
    assert (s.start_iteration, s.total_iterations, s.terrain_start) == (800, 2000, 1100)
    assert s.total_iterations - s.start_iteration == 1200
    assert s.terrain_start - s.start_iteration == 300
    assert reward_factor(s, s.start_iteration) == 1.0


def test_from_zero_soft_run_trains_2000_iterations_with_restarted_curricula():
    s = _schedule("contact=soft", "curriculum.soft_count=from_zero")
    # The report's reading: the twin's 800 iterations, then 2000 soft ones from 0.
    assert (s.start_iteration, s.total_iterations, s.terrain_start) == (0, 2000, 1100)
    assert s.transfer_iteration == 800
    assert reward_factor(s, 0) == 0.0 and reward_factor(s, 199) == 0.0
    assert reward_factor(s, 224) == pytest.approx(25 / 50)  # (224 - 200 + 1) / 50
    assert terrain_difficulty(s, 1099) == 0.0
    # 50 iterations past the start: one terrain update of 50 x 0.75e-3
    assert terrain_difficulty(s, 1150) == pytest.approx(50 * 0.75e-3)


def test_soft_count_is_checked_when_the_config_is_composed():
    with pytest.raises(Exception, match="soft_count"):
        compose(["curriculum.soft_count=from_twenty"])


def test_soft_iterations_give_the_soil_phase_its_own_length_and_curricula():
    s = _schedule("contact=soft", "curriculum.soft_count=from_zero", "scale.soft_iterations=1000")
    # 1000 soft iterations: counts scale by 1000 / 2000 (terrain 1100 -> 550, smoothing off
    # 200 -> 100, difficulty rate doubled); the transfer stays the twin's: 800 of its 2000.
    assert (s.start_iteration, s.total_iterations, s.terrain_start) == (0, 1000, 550)
    assert (s.transfer_iteration, s.smoothing_off) == (800, 100)
    assert s.terrain_rate_per_iteration == pytest.approx(2 * 0.75e-3)
    # Counting on from the twin's 800: 1500 ends the soft run after 700 of its own.
    s = _schedule("contact=soft", "scale.soft_iterations=1500")
    assert (s.start_iteration, s.total_iterations) == (800, 1500)


def test_soft_iterations_leave_a_rigid_run_alone():
    assert _schedule("contact=rigid", "scale.soft_iterations=1000").total_iterations == 2000


def test_a_soil_phase_that_would_end_before_the_twins_count_starts_is_refused():
    with pytest.raises(
        Exception,
        match=r"scale\.soft_iterations = 700: must be >= the "
        r"transfer iteration 800",
    ):
        _schedule("contact=soft", "scale.soft_iterations=700")
    with pytest.raises(
        Exception,
        match=r"scale\.soft_iterations = -1: must be null or an "
        r"integer >= 0",
    ):
        _schedule("contact=soft", "scale.soft_iterations=-1")
