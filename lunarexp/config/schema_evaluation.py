"""Config section of the evaluation traversals: scenarios, power sampling, stance rule,
friction and terrain of the evaluation (typed; fields documented where declared)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from omegaconf import MISSING


class PowerSampling(str, Enum):
    """How evaluation reads joint torque and power for each control step.

    ``physics``: interval means over the control step's physics substeps of
    max(tau qdot, 0), tau qdot, |tau| and tau^2, and the peak |tau| (400 / 800 Hz, the same
    reading for both contact models). ``step_end``: one reading at the end of each control
    step, as the report did; it misses what happens between readings (impact peaks, the
    power of a fast swing).
    """

    physics = "physics"
    step_end = "step_end"


@dataclass
class ScenarioConfig:
    """One evaluation traversal type."""

    name: str = MISSING
    speed_m_s: float = MISSING
    """Forward command in the base frame."""
    duration_s: float = MISSING


@dataclass
class StanceConfig:
    """Stance detection for the gait measures, one rule for both contact models, on the
    vertical ground force of each foot recorded per control step (lunarexp.analysis.gait:
    StanceRule). Defaults: 20 % / 10 % of the static foot load 13.5 x 1.62 / 4 = 5.47 N."""

    touchdown_n: float = 1.1
    """A foot touches down when its force rises above this, N."""
    liftoff_n: float = 0.55
    """A foot in stance lifts off when its force falls below this, N (<= touchdown_n)."""
    min_stance_s: float = 0.06
    """A shorter stance is a graze and counts as swing, s (3 control steps at 50 Hz)."""
    min_swing_s: float = 0.06
    """A shorter swing is contact flicker and counts as stance, s."""


@dataclass
class EvalConfig:
    """Evaluation traversals (report: 100 x slow and fast over gently sloped terrain)."""

    name: str = "report"
    scenarios: list[ScenarioConfig] = field(default_factory=list)
    side_fraction_max: float = 0.5
    """Side command uniform in [-f, f] x forward speed."""
    yaw_rate_max_rad_s: float = 0.05
    """Yaw-rate command uniform in [-max, max]."""
    terrain_difficulty: float = 0.3
    """'Gently sloped': difficulty of the perlin terrain during evaluation (0 = flat), the
    same everywhere on it (terrain.uniform_amplitude): every traversal meets one roughness."""
    seed_offset: int = 1000
    """Evaluation RNG seed = run seed + this (commands, start poses and terrain: traversal i
    of a rigid run and of its soft twin get the same ones)."""
    friction: float | None = 0.3
    """Sliding friction of the feet on rigid ground in every rigid traversal (the report
    compares the models at 0.3; under the soil, soft keeps contact.friction.soft_fallback,
    also 0.3). null: training's randomisation (contact.friction), drawn from the evaluation
    seed. Stored per rollout in rollouts.friction."""
    store_foot_samples: bool = True
    power_sampling: PowerSampling = PowerSampling.physics
    """physics (default): joint torque and power as means over the physics substeps of each
    control step; step_end: one reading at each control step's end (the report's). Stored
    per rollout in rollouts.power_sampling. See PowerSampling."""
    stance: StanceConfig = field(default_factory=StanceConfig)
    """Stance rule of foot_samples.contact and the gait table."""
    distance_window_s: float = 1.0
    """Width of the moving average that low-passes the base path before its length is
    taken as the traversal's distance_m, s (lunarexp.analysis.metrics.DISTANCE_WINDOW_S;
    0 = the raw path, which rollouts.path_length_m keeps)."""
