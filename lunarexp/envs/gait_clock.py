"""The gait clock: a phase per environment that the policy observes and the ``gait_phase``
reward term reads, so a deterministic policy has a rhythm to step to.

The clock runs only when the ``gait_phase`` term has a nonzero weight
(:func:`lunarexp.rewards.gait_clock_hz`); it starts at phase 0 at every reset (the
environment zeroes ``phase`` with its other histories) and advances by its frequency x
control period per step, the frequency rising with the commanded speed when
``hz_per_m_s`` > 0. Its observation is (sin, cos) of 2 pi phase, appended after the
report's observation terms.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Phase offsets of the feet (fl, rl, rr, fr) in a trot: diagonal pairs move together.
TROT_PHASE_OFFSETS = np.array([0.0, 0.5, 0.0, 0.5])


def foot_swing_progress(phase: np.ndarray, duty: float) -> np.ndarray:
    """(N, 4) how far through its swing each foot of a trot is at clock phase ``phase``
    (N,): each foot's cycle is its phase plus its :data:`TROT_PHASE_OFFSETS`, in stance for
    the first ``duty`` of it (progress 0) and then in swing, progress rising from 0 to 1."""
    foot = (phase[:, None] + TROT_PHASE_OFFSETS) % 1.0
    return np.where(foot > duty, (foot - duty) / (1.0 - duty), 0.0)


class GaitClock:
    """Phases in [0, 1) of N environments, each advancing at ``frequency_hz`` +
    ``hz_per_m_s`` x its commanded planar speed (m/s), with each foot in stance for the
    first ``duty`` of its cycle; ``frequency_hz`` 0: no clock."""

    def __init__(self, frequency_hz: float, hz_per_m_s: float, duty: float, num_envs: int):
        self.frequency_hz = float(frequency_hz)
        self.hz_per_m_s = float(hz_per_m_s)
        self.duty = float(duty)
        self.phase = np.zeros(num_envs)

    def frequencies_hz(self, commands: np.ndarray) -> np.ndarray:
        """(N,) clock frequency, Hz, under (N, 3) body-frame commands (vx, vy, yaw rate)."""
        return self.frequency_hz + self.hz_per_m_s * np.linalg.norm(commands[:, :2], axis=1)

    @property
    def on(self) -> bool:
        return self.frequency_hz > 0

    def tick(self, env) -> dict[str, np.ndarray]:
        """Advance one control step of ``env`` (a QuadrupedEnv) and return the snapshot
        fields the clock terms read: ``gait_phase``, ``foot_swing_progress`` and
        ``foot_clearance_m`` (nothing without a clock)."""
        if not self.on:
            return {}
        self.phase = (self.phase + self.frequencies_hz(env.commands) * env.control_dt) % 1.0
        feet = env.site_xpos[:, env.info.foot_sites]
        return {
            "gait_phase": self.phase.copy(),
            "foot_swing_progress": foot_swing_progress(self.phase, self.duty),
            "foot_clearance_m": foot_clearances_m(
                feet, env.ground_under, float(env.cfg.robot.foot_radius_m), env.soil_offset_m
            ),
        }

    def observations(self) -> list[np.ndarray]:
        """The clock's observation terms: [(N, 2) sin and cos of the phase angle], or none
        without a clock."""
        if not self.on:
            return []
        angle = 2.0 * np.pi * self.phase
        return [np.column_stack([np.sin(angle), np.cos(angle)])]


def foot_clearances_m(
    foot_pos_w: np.ndarray,
    ground_under: Callable,
    foot_radius_m: float,
    surface_offset_m: float = 0.0,
) -> np.ndarray:
    """(N, 4) height of each foot sphere's lowest point above the surface under its centre,
    m (negative when sunk): centre height minus the radius minus the ground height there
    plus ``surface_offset_m`` (the soil layer's depth in soft).

    Args:
        foot_pos_w: (N, 4, 3) foot sphere centres, world frame, m.
        ground_under: (..., 2) world x, y -> (ground height (...), normal), as the env's.
    """
    ground_z, _ = ground_under(foot_pos_w[..., :2])
    return foot_pos_w[..., 2] - foot_radius_m - ground_z - surface_offset_m
