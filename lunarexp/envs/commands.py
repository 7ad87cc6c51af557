"""Velocity commands: base-frame (vx m/s, vy m/s, yaw rate rad/s)."""

from __future__ import annotations

import numpy as np


def sample_commands(env_cfg, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) commands uniform in the configured ranges (report: U[-1, 1] m/s for vx and vy,
    U[-0.75, 0.75] rad/s for the yaw rate)."""
    lo = np.array([env_cfg.cmd_vx_range[0], env_cfg.cmd_vy_range[0], env_cfg.cmd_yaw_rate_range[0]])
    hi = np.array([env_cfg.cmd_vx_range[1], env_cfg.cmd_vy_range[1], env_cfg.cmd_yaw_rate_range[1]])
    return rng.uniform(lo, hi, size=(n, 3))
