"""One way through an evaluation environment: set it up for a scenario (or for free
driving), then step it with a policy, one :class:`~lunarexp.envs.step_record.StepRecord`
per control step. Evaluation (:func:`lunarexp.evaluate.traversals.run_scenario`), the
replay of a stored traversal and the interactive viewer all go through here, so a replay
is the evaluation re-run by construction.

Set-up, in order: the evaluation config (:func:`eval_config`: gently sloped terrain of one
amplitude), the env with no time-out inside a traversal, the reward curriculum at 1, the
evaluation friction on rigid feet, step records on; then, for a scenario, its commands and
start poses drawn from its seed alone (:func:`scenario_draws`), and one reset.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import torch
from omegaconf import OmegaConf

from lunarexp.config import compose, option_value
from lunarexp.envs import make_env
from lunarexp.evaluate.start_poses import EDGE_MARGIN_M, draw_start_poses


def eval_config(cfg):
    """The run's config with the evaluation terrain (gently sloped Perlin at
    eval.terrain_difficulty with one amplitude everywhere; flat when that is 0)."""
    ecfg = OmegaConf.merge(cfg, {})
    if float(cfg.eval.terrain_difficulty) > 0:
        if option_value(ecfg.terrain.kind) != "perlin":
            ecfg.terrain = compose(["terrain=perlin_gentle"], validate_config=False).terrain
        ecfg.terrain.difficulty = float(cfg.eval.terrain_difficulty)
        ecfg.terrain.uniform_amplitude = True
    return ecfg


def scenario_commands(eval_cfg, speed_m_s: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) base-frame commands: vx = ``speed_m_s``; vy (m/s) and yaw rate (rad/s) uniform within
    the ``eval`` limits."""
    vy = rng.uniform(-1, 1, n) * float(eval_cfg.side_fraction_max) * speed_m_s
    yaw = rng.uniform(-1, 1, n) * float(eval_cfg.yaw_rate_max_rad_s)
    return np.column_stack([np.full(n, speed_m_s), vy, yaw])


def scenario_steps(cfg, scenario) -> int:
    """Control steps of one traversal of ``scenario`` (its duration at this scale)."""
    return max(
        1,
        int(
            round(
                float(scenario.duration_s)
                * float(cfg.scale.eval_duration_scale)
                * float(cfg.env.control_hz)
            )
        ),
    )


def scenario_draws(cfg, scenario, n: int, seed: int, interior_half_m: float):
    """Commands (n, 3), start positions (n, 2) and headings (n,) of one scenario's traversals,
    drawn from ``seed`` alone (so rigid and soft runs get the same), the paths kept
    ``EDGE_MARGIN_M`` inside the square |x|, |y| <= ``interior_half_m``."""
    rng = np.random.default_rng(seed)
    commands = scenario_commands(cfg.eval, float(scenario.speed_m_s), n, rng)
    duration_s = scenario_steps(cfg, scenario) / float(cfg.env.control_hz)
    start_xy, start_yaw = draw_start_poses(
        commands, duration_s, interior_half_m - EDGE_MARGIN_M, rng
    )
    return commands, start_xy, start_yaw


def prepare_env(cfg, n: int, seed: int, max_steps: int | None):
    """An evaluation env of ``n`` environments: eval terrain and friction, curriculum at 1,
    step records on, no time-out before ``max_steps`` (None: never)."""
    ecfg = eval_config(cfg)
    env = make_env(ecfg, num_envs=n, seed=seed, terrain_difficulty=float(ecfg.terrain.difficulty))
    env.max_episode_length = 10**9 if max_steps is None else int(max_steps) + 1
    env.rewards.curriculum_factor = 1.0
    env.record_steps = True
    if not env.contact.granular and cfg.eval.friction is not None:
        env.set_friction(float(cfg.eval.friction))
    return env


@dataclass
class Scenario:
    """An env reset at one scenario's start poses with its commands."""

    env: object
    commands: np.ndarray
    """(n, 3) base-frame commands, fixed for the traversal."""
    steps: int
    """Control steps of one traversal."""
    obs: object
    """The first observations."""


def setup_scenario(cfg, scenario, n: int, seed: int) -> Scenario:
    """The env of ``n`` traversals of ``scenario`` drawn from ``seed``, reset and ready."""
    steps = scenario_steps(cfg, scenario)
    env = prepare_env(cfg, n, seed, steps)
    commands, start_xy, start_yaw = scenario_draws(
        cfg, scenario, n, seed, env.terrain.interior_half_m
    )
    env.set_start_poses(start_xy, start_yaw)
    env.set_commands(commands)
    env.reset()
    return Scenario(env, commands, steps, env.get_observations())


def drive(
    env,
    policy,
    obs,
    steps: int | None = None,
    before_step: Callable[[int, object], object] | None = None,
) -> Iterator:
    """Step ``env`` with ``policy`` (a deterministic actor) ``steps`` times (None: until the
    caller stops), yielding each step's StepRecord. ``before_step(t, obs)`` may change the
    env (e.g. the viewer's commands) and returns the observations to act on."""
    t = 0
    while steps is None or t < steps:
        if before_step is not None:
            obs = before_step(t, obs)
        with torch.inference_mode():
            obs, _, _, extras = env.step(policy(obs))
        yield extras["step"]
        t += 1
