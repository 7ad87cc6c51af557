"""Velocity commands: base-frame (vx m/s, vy m/s, yaw rate rad/s).

Each environment has a *target* command, drawn from the configured ranges (``sample_commands``;
training, again every ``env.command_resample_s``) or fixed (evaluation), and the command in
force, which the policy sees and the rewards compare with: the target ramped in over
``env.command_ramp_s`` after each reset (the same rule for every contact model), the target
itself once the ramp is over or when there is none (the report's).
"""

from __future__ import annotations

import numpy as np


def sample_commands(
    env_cfg, n: int, rng: np.random.Generator, *, speed_draw: bool = True
) -> np.ndarray:
    """(n, 3) commands. With ``env_cfg.cmd_speed_max_m_s`` null (the report's), uniform in
    the configured box (report: U[-1, 1] m/s for vx and vy, U[-0.75, 0.75] rad/s for the
    yaw rate). With a speed, the planar part is a speed uniform in [0, speed] along a
    heading uniform in [0, 2 pi): in the box a command slower than a quarter of its
    half-width is drawn 5 % of the time (pi / 64), here 25 %. With
    ``env_cfg.cmd_speed_share`` below 1, each command is drawn that way with that
    probability and from the box otherwise. ``speed_draw`` false ignores the speed (a rigid
    run under ``env_cfg.cmd_speed_soil_only``)."""
    lo = np.array([env_cfg.cmd_vx_range[0], env_cfg.cmd_vy_range[0], env_cfg.cmd_yaw_rate_range[0]])
    hi = np.array([env_cfg.cmd_vx_range[1], env_cfg.cmd_vy_range[1], env_cfg.cmd_yaw_rate_range[1]])
    commands = rng.uniform(lo, hi, size=(n, 3))
    speed_max = env_cfg.cmd_speed_max_m_s
    if speed_max is not None and speed_draw:
        # Drawn after the box so that the yaw rate is the same draw in both modes.
        speed = rng.uniform(0.0, float(speed_max), size=n)
        heading = rng.uniform(0.0, 2.0 * np.pi, size=n)
        disc = np.stack([speed * np.cos(heading), speed * np.sin(heading)], axis=1)
        share = float(env_cfg.cmd_speed_share)
        # No extra draw at share 1, so runs with the speed alone replay as before.
        take = np.ones(n, bool) if share >= 1.0 else rng.uniform(size=n) < share
        commands[take, :2] = disc[take]
    return commands


def ramp_factor(episode_steps: np.ndarray, ramp_steps: int) -> np.ndarray:
    """(N,) share of its target an episode commands ``episode_steps`` control steps after its
    reset: min(1, steps / ramp_steps), from 0 at the reset to 1 after ``ramp_steps`` steps;
    1 throughout when ``ramp_steps`` is 0."""
    steps = np.asarray(episode_steps, dtype=float)
    if ramp_steps <= 0:
        return np.ones_like(steps)
    return np.minimum(1.0, steps / ramp_steps)


class Commands:
    """The (N, 3) target and in-force commands of a batch of environments (module docstring).

    ``value`` is updated in place, so a view of it stays current.
    """

    def __init__(self, env_cfg, n: int, control_dt_s: float, *, speed_draw: bool = True):
        self.env_cfg = env_cfg
        self.speed_draw = speed_draw
        self.ramp_steps = int(round(float(env_cfg.command_ramp_s) / control_dt_s))
        self.target = np.zeros((n, 3))
        self.value = np.zeros((n, 3))
        self.fixed = False

    def resample(
        self, env_ids: np.ndarray, episode_steps: np.ndarray, rng: np.random.Generator
    ) -> None:
        """Draw new targets for ``env_ids`` (unless fixed) and put them in force, ramped by
        the episodes' steps since their reset (``episode_steps``, all environments)."""
        if len(env_ids) == 0:
            return
        if not self.fixed:
            self.target[env_ids] = sample_commands(
                self.env_cfg, len(env_ids), rng, speed_draw=self.speed_draw
            )
        self.ramp(env_ids, episode_steps)

    def fix(self, commands: np.ndarray, episode_steps: np.ndarray) -> None:
        """Fix every target (evaluation): no draws afterwards; still ramped after resets."""
        self.target[:] = commands
        self.fixed = True
        self.ramp(np.arange(len(self.target)), episode_steps)

    def ramp(self, env_ids: np.ndarray, episode_steps: np.ndarray) -> None:
        """Put in force the targets of ``env_ids`` scaled by their ramp factor."""
        factor = ramp_factor(np.asarray(episode_steps)[env_ids], self.ramp_steps)
        self.value[env_ids] = self.target[env_ids] * factor[:, None]
