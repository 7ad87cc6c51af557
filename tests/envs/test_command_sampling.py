"""How training commands are drawn (``env.cmd_speed_max_m_s``): the report's independent
vx, vy in a box, or a planar speed uniform in [0, max] along a uniform heading. Expected
shares are from the two distributions' areas, not from the sampler."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lunarexp.config import ConfigError, compose
from lunarexp.envs.commands import sample_commands

N = 40_000  # binomial standard error of a share near 0.25: 0.002


def _env(*overrides: str):
    return compose(
        [
            "env.cmd_vx_range=[-0.5,0.5]",
            "env.cmd_vy_range=[-0.5,0.5]",
            "env.cmd_yaw_rate_range=[-0.5,0.5]",
            *overrides,
        ]
    ).env


def _speeds(commands: np.ndarray) -> np.ndarray:
    return np.hypot(commands[:, 0], commands[:, 1])


def test_the_box_draws_slow_commands_as_rarely_as_its_area_says():
    # Speed below 0.125 in the square of half-width 0.5: pi 0.125^2 / 1 = pi / 64.
    cmds = sample_commands(_env(), N, np.random.default_rng(0))
    assert abs(np.mean(_speeds(cmds) < 0.125) - math.pi / 64) < 0.006
    assert cmds[:, :2].min() >= -0.5 and cmds[:, :2].max() <= 0.5


def test_the_speed_mode_draws_speeds_uniformly_and_headings_in_all_directions():
    cmds = sample_commands(_env("env.cmd_speed_max_m_s=0.5"), N, np.random.default_rng(0))
    speed = _speeds(cmds)
    assert speed.max() <= 0.5
    for q in (0.125, 0.25, 0.375):  # uniform on [0, 0.5]: share below q is q / 0.5
        assert abs(np.mean(speed < q) - q / 0.5) < 0.01
    heading = np.arctan2(cmds[:, 1], cmds[:, 0])
    shares = np.histogram(heading, bins=8, range=(-math.pi, math.pi))[0] / N
    assert np.all(np.abs(shares - 1 / 8) < 0.01)
    # The evaluation's slow command, 0.2 m/s, lies in the band 0.1-0.3 m/s: 40 % of draws
    # here, pi (0.3^2 - 0.1^2) = 25 % in the box.
    assert abs(np.mean((speed > 0.1) & (speed < 0.3)) - 0.4) < 0.01


def test_the_yaw_rate_is_the_same_draw_in_both_modes():
    box = sample_commands(_env(), 100, np.random.default_rng(3))
    disc = sample_commands(_env("env.cmd_speed_max_m_s=0.4"), 100, np.random.default_rng(3))
    assert np.array_equal(box[:, 2], disc[:, 2])
    assert not np.allclose(box[:, :2], disc[:, :2])


@pytest.mark.parametrize("value", ["0.0", "-0.2", "0.6"])
def test_a_speed_that_is_not_positive_or_leaves_the_box_is_refused(value):
    with pytest.raises(ConfigError, match=r"env.cmd_speed_max_m_s.*inside env.cmd_vx_range"):
        _env(f"env.cmd_speed_max_m_s={value}")


def test_an_asymmetric_box_cannot_hold_the_disc():
    with pytest.raises(ConfigError, match="env.cmd_speed_max_m_s"):
        _env("env.cmd_vx_range=[0.0,0.5]", "env.cmd_speed_max_m_s=0.3")


def test_a_share_of_speed_draws_mixes_the_two_distributions_by_their_areas():
    # Slower than 0.25 m/s: half the draws from the disc (0.25 / 0.5 of them) and half from
    # the box (pi 0.25^2 of its unit area): 0.5 x 0.5 + 0.5 x 0.196 = 0.348.
    cmds = sample_commands(
        _env("env.cmd_speed_max_m_s=0.5", "env.cmd_speed_share=0.5"), N, np.random.default_rng(0)
    )
    speed = _speeds(cmds)
    assert abs(np.mean(speed < 0.25) - (0.25 + 0.5 * math.pi * 0.25**2)) < 0.01
    # Only box draws reach the square's corners beyond the disc: pi/4 of the box is inside
    # the disc, so (1 - pi/4) / 2 = 10.7 % of all draws lie outside it.
    assert abs(np.mean(speed > 0.5) - 0.5 * (1 - math.pi / 4)) < 0.01


def test_share_one_draws_nothing_more_than_the_speed_mode_did():
    """At the default share the stream is the box (n, 3), then n speeds, then n headings, as
    before the share existed, so runs trained with the speed alone replay."""
    env = _env("env.cmd_speed_max_m_s=0.4")
    assert env.cmd_speed_share == 1.0
    rng = np.random.default_rng(5)
    cmds = sample_commands(env, 200, rng)
    ref = np.random.default_rng(5)
    ref.uniform(size=(200, 3))
    speed, heading = ref.uniform(0.0, 0.4, 200), ref.uniform(0.0, 2.0 * math.pi, 200)
    np.testing.assert_allclose(cmds[:, 0], speed * np.cos(heading))
    np.testing.assert_allclose(cmds[:, 1], speed * np.sin(heading))
    assert rng.uniform() == ref.uniform()  # the next draw is the same: nothing extra taken


@pytest.mark.parametrize("value", ["-0.1", "1.5"])
def test_a_share_outside_zero_to_one_is_refused(value):
    with pytest.raises(ConfigError, match=r"env.cmd_speed_share.*\[0, 1\]"):
        _env("env.cmd_speed_max_m_s=0.5", f"env.cmd_speed_share={value}")


def test_a_share_without_a_speed_is_refused():
    with pytest.raises(ConfigError, match=r"env.cmd_speed_share.*env.cmd_speed_max_m_s is null"):
        _env("env.cmd_speed_share=0.5")


def test_without_the_speed_draw_the_stream_is_the_box_alone():
    speed = _env("env.cmd_speed_max_m_s=0.5", "env.cmd_speed_share=0.5")
    rng, ref = np.random.default_rng(3), np.random.default_rng(3)
    np.testing.assert_array_equal(
        sample_commands(speed, 500, rng, speed_draw=False), sample_commands(_env(), 500, ref)
    )
    assert rng.uniform() == ref.uniform()


def test_soil_only_speed_draws_reach_the_soft_env_and_not_the_rigid_one():
    from lunarexp.envs.quadruped_env import QuadrupedEnv

    speed = [
        "runtime.sim_threads=1",
        "env.cmd_vx_range=[-0.5,0.5]",
        "env.cmd_vy_range=[-0.5,0.5]",
        "env.cmd_speed_max_m_s=0.5",
    ]
    for contact, draws in (("rigid", False), ("soft", True)):
        only = QuadrupedEnv(
            compose([*speed, f"contact={contact}", "env.cmd_speed_soil_only=true"]), num_envs=1
        )
        both = QuadrupedEnv(compose([*speed, f"contact={contact}"]), num_envs=1)
        assert (only.command.speed_draw, both.command.speed_draw) == (draws, True), contact


def test_soil_only_without_a_speed_is_refused():
    with pytest.raises(ConfigError, match=r"env.cmd_speed_soil_only.*no speed draw"):
        _env("env.cmd_speed_soil_only=true")
