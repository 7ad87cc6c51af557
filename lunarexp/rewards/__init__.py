"""Weighted sum of reward terms, with the smoothing curriculum and per-term logging."""

from __future__ import annotations

import numpy as np

from lunarexp.rewards.terms import (
    TERMS,
    StepSnapshot,
    gait_clock_hz,
    gait_clock_params,
    term_param_problems,
    term_params,
    term_params_of,
)

__all__ = [
    "TERMS",
    "RewardManager",
    "StepSnapshot",
    "gait_clock_hz",
    "gait_clock_params",
    "term_param_problems",
    "term_params_of",
]


class RewardManager:
    """reward = sum_k w_k c_k f_k(snapshot) dt, with c_k the curriculum factor for the
    smoothing group and 1 otherwise; dt is the control period when ``scale_by_dt``.

    Terms with zero weight are skipped. The total is not clipped. Each term gets its
    parameters from ``reward.params.<term>`` over the defaults in its signature.
    """

    def __init__(self, reward_cfg, control_dt_s: float):
        unknown = [
            n for n in list(reward_cfg.weights) + list(reward_cfg.smoothing) if n not in TERMS
        ]
        if unknown:
            raise KeyError(f"unknown reward terms {unknown}; known: {sorted(TERMS)}")
        self.weights = {n: float(w) for n, w in reward_cfg.weights.items() if float(w) != 0.0}
        self.smoothing = set(reward_cfg.smoothing)
        given = {n: dict(v) for n, v in (reward_cfg.get("params") or {}).items()}
        problems = [p for n, v in given.items() for p in term_param_problems(n, v)]
        if problems:
            raise KeyError("; ".join(problems))
        self.params = {n: term_params(reward_cfg, n) for n in self.weights}
        self.dt = float(control_dt_s) if reward_cfg.scale_by_dt else 1.0
        self.curriculum_factor = 1.0

    def compute(self, snapshot: StepSnapshot) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Total reward (N,) and each weighted term (N,) by name."""
        n = snapshot.cmd.shape[0]
        total = np.zeros(n)
        parts: dict[str, np.ndarray] = {}
        for name, weight in self.weights.items():
            factor = self.curriculum_factor if name in self.smoothing else 1.0
            value = weight * factor * self.dt * TERMS[name](snapshot, **self.params[name])
            parts[name] = value
            total += value
        return total, parts
