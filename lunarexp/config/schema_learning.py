"""Config sections of learning: reward terms and weights, curricula, PPO, scale presets and
the environment's episode and command settings (typed; fields documented where declared)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from lunarexp.config.roles import (
    GRANULAR_ONLY,
    HASHED_UNLESS_DEFAULT,
    POLICY_INTERFACE,
    SOIL_SPEED,
    role,
)


class SoftIterationCount(str, Enum):
    """How a soft run that starts from its rigid twin's checkpoint counts its iterations.

    ``continue_twin``: the soft run takes over the twin's count at the transfer iteration
    and trains up to ``scale.iterations`` (report scale: 1200 soft iterations, 800..2000),
    so both models get the same number of PPO iterations in all and one schedule (terrain
    from iteration 1100 = the 300th soft iteration). ``from_zero``: the report's wording
    ("start training from 0 episodes", "2000 episodes of training"): the soft run counts
    from 0, trains ``scale.iterations`` of its own (2000 after the twin's 800) and every
    curriculum runs on that count (smoothing off again for its first 200, terrain from
    soft iteration 1100).
    """

    continue_twin = "continue_twin"
    from_zero = "from_zero"


class Mirror(str, Enum):
    """A reflection of the base frame that maps the robot onto itself (``ppo.symmetry``;
    the maps themselves: lunarexp.robot.symmetry)."""

    left_right = "left_right"
    front_back = "front_back"


@dataclass
class RewardConfig:
    """Reward terms (lunarexp.rewards.terms) and their weights.

    Each step's reward is sum_k weight_k x term_k x dt_control, with the smoothing terms'
    weights multiplied by the curriculum factor. Terms with weight 0 are not computed.
    The total is not clipped (negative totals are kept: clipping at 0 hides penalties early
    in training, when they matter)."""

    name: str = "report"
    weights: dict[str, float] = field(default_factory=dict)
    """Weight per term name; names are checked against the registry at start-up."""
    smoothing: list[str] = field(default_factory=list)
    """Names of the terms scaled by the reward curriculum (report: smoothing group)."""
    # Any, not float: OmegaConf refuses an int (sigma_sq=1) in a float-typed nested dict;
    # the values are checked as numbers against each term at start-up instead.
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Parameters per term, ``params.<term>.<name>``, over the defaults of the term's
    signature (e.g. ``params.track_lin_vel.sigma_sq``, the tracking kernel's width in
    (m/s)^2); names are checked against the signature at start-up."""
    scale_by_dt: bool = True
    """Multiply each term by the control period (rsl-rl/legged_gym convention)."""


@dataclass
class CurriculumConfig:
    """Reward and terrain curricula, in iterations of the report's 2000-iteration run."""

    name: str = "report"
    reference_iterations: int = 2000
    """Iteration count the numbers below are written for; they scale to scale.iterations."""
    smoothing_off_iterations: int = 200
    """Smoothing terms are off (factor 0) for this many iterations..."""
    smoothing_ramp_iterations: int = 50
    """...then ramp linearly to 1 over this many."""
    terrain_start_rigid: int = 1000
    """Perlin terrain starts here for rigid contact..."""
    terrain_start_soft: int = field(
        default=1100, metadata=role(GRANULAR_ONLY, why="only a granular run trains with it")
    )
    """...and here for RFT contact."""
    terrain_update_every: int = 50
    """Terrain is regenerated every this many iterations."""
    terrain_difficulty_per_iteration: float = 0.75e-3
    """Difficulty rise per (report-scale) iteration after the start."""
    transfer_iteration: int = field(
        default=800, metadata=role(GRANULAR_ONLY, why="only a granular run trains with it")
    )
    """A soft run starts from its rigid twin's checkpoint at this iteration."""
    soft_count: SoftIterationCount = field(
        default=SoftIterationCount.continue_twin,
        metadata=role(GRANULAR_ONLY, why="only a granular run trains with it"),
    )
    """Where the transferred soft run's own count starts (see SoftIterationCount):
    continue_twin (default: same PPO iteration budget for both models) or from_zero (the
    report's reading)."""
    soil_phase_on_rigid: bool = field(
        default=False, metadata=role(HASHED_UNLESS_DEFAULT, why="added after runs were recorded")
    )
    """Train a rigid run as a soil phase, with rigid contact: it starts from its twin (the
    same config with this key false) at the transfer iteration and trains exactly as a
    granular run would (``scale.soft_iterations``, ``soft_count``, ``terrain_start_soft``,
    the speed draw of ``env.cmd_speed_soil_only``). The budget-matched rigid control of
    the rigid-vs-soil study (docs/study.md); rigid contact only. Left out of the config
    hash while false (``HASH_OMITTED_AT_DEFAULT``), so earlier runs keep their hashes."""


@dataclass
class PPOConfig:
    """rsl-rl-lib 5.x PPO settings (report's training table)."""

    name: str = "report"
    actor_hidden_dims: list[int] = field(default_factory=lambda: [512, 256, 128])
    critic_hidden_dims: list[int] = field(default_factory=lambda: [512, 256, 128])
    activation: str = "elu"
    init_std: float = 1.0
    """Initial std of the Gaussian action distribution."""
    obs_normalization: bool = True
    """Empirical observation normalisation in actor and critic (stored with the run)."""
    gamma: float = 0.99
    lam: float = 0.95
    learning_rate: float = 1.0e-3
    entropy_coef: float = 0.007
    clip_param: float = 0.2
    max_grad_norm: float = 0.95
    num_mini_batches: int = 4
    num_learning_epochs: int = 4
    value_loss_coef: float = 1.0
    use_clipped_value_loss: bool = True
    schedule: str = "adaptive"
    """Learning-rate schedule: adaptive (KL-driven) or fixed."""
    desired_kl: float = 0.01
    num_steps_per_env: int = 24
    """Control steps per environment per iteration (rollout length)."""
    save_interval: int = 50
    """Checkpoint every this many iterations (and at the end)."""
    check_for_nan: bool = True
    """Stop training when observations, rewards or losses hold NaN / inf (rsl-rl's
    ``check_for_nan``); the environment already resets diverged simulations itself."""
    symmetry: list[str] = field(default_factory=list)
    """Mirror symmetries of the robot for rsl-rl's symmetry extension: distinct
    :class:`Mirror` names (``left_right``, ``front_back``); empty: off (report)."""
    symmetry_augmentation: bool = True
    """With ``symmetry``: append the mirror images of every sample to each mini-batch."""
    symmetry_mirror_loss_coeff: float = 0.0
    """With ``symmetry``: weight of the mirror loss (policy vs its mirrored self); 0 logs
    it without training on it."""


@dataclass
class ScaleConfig:
    """How much compute a run spends: smoke (CI), quick and medium (one machine), paper
    (cluster)."""

    name: str = "smoke"
    num_envs: int = 16
    """Parallel environments (>= 1)."""
    iterations: int = 4
    """PPO iterations (>= 0; 0 evaluates the untrained policy)."""
    eval_traversals: int = 2
    """Traversals per evaluation scenario (report: 100)."""
    eval_duration_scale: float = 1.0
    """Multiplies each scenario's duration (and so its distance); 1 = the report's."""
    transfer_iteration: int | None = field(
        default=None, metadata=role(GRANULAR_ONLY, why="only a granular run trains with it")
    )
    """Absolute override of the scaled curriculum.transfer_iteration."""
    soft_iterations: int | None = field(
        default=None, metadata=role(GRANULAR_ONLY, why="only a granular run trains with it")
    )
    """Iterations a granular run (or a soil phase on rigid ground,
    ``curriculum.soil_phase_on_rigid``) trains to, on its own count
    (curriculum.soft_count), its curricula scaled to it; null = ``iterations``. The rigid
    twin trains ``iterations`` either way (and its transfer iteration scales with those),
    so a soil phase of its own length can start from a longer rigid run."""


@dataclass
class EnvConfig:
    """Task settings shared by both contact models (report)."""

    control_hz: float = field(
        default=50.0,
        metadata=role(
            POLICY_INTERFACE,
            why="the control rate (the observed angular-velocity history is spaced by it, "
            "and each action is held for one control step)",
        ),
    )
    episode_s: float = 20.0
    action_scale: float = field(
        default=0.3,
        metadata=role(
            POLICY_INTERFACE,
            why="the action scale (joint target = action_scale x action + default pose)",
        ),
    )
    """q* = action_scale x a + q_default."""
    command_resample_s: float = 10.0
    command_ramp_s: float = 0.0
    """After each reset the command the policy sees, and is rewarded for, rises linearly from
    zero to the drawn (or, in evaluation, fixed) one over this many seconds; 0 = at once
    (the report's). A command resampled during an episode changes at once."""
    cmd_vx_range: list[float] = field(default_factory=lambda: [-1.0, 1.0])
    cmd_vy_range: list[float] = field(default_factory=lambda: [-1.0, 1.0])
    cmd_yaw_rate_range: list[float] = field(default_factory=lambda: [-0.75, 0.75])
    cmd_speed_max_m_s: float | None = field(
        default=None, metadata=role(SOIL_SPEED, why="the speed draw of the training commands")
    )
    """null (the report's): vx and vy uniform in their ranges, independently. A number:
    the planar command's speed uniform in [0, this] and its heading uniform in all
    directions (the disc must lie inside the vx and vy ranges), so slow commands are drawn
    as often as fast ones; the yaw rate is drawn as before."""
    cmd_speed_share: float = field(
        default=1.0, metadata=role(SOIL_SPEED, why="the speed draw of the training commands")
    )
    """With ``cmd_speed_max_m_s`` set: the share of planar commands drawn as a speed, each
    draw independently; the rest come from the vx, vy box as with null. 1 = all."""
    cmd_speed_soil_only: bool = field(
        default=False, metadata=role(SOIL_SPEED, why="the speed draw of the training commands")
    )
    """With ``cmd_speed_max_m_s`` set: only granular (soil) runs draw speeds; rigid runs, a
    soft run's rigid twin among them, draw from the box, so the twin is the plain rigid run.
    A named asymmetry of the training commands (docs/fair-comparison.md); evaluation fixes
    its commands either way."""
    policy_sees_base_linvel: bool = field(
        default=False,
        metadata=role(
            POLICY_INTERFACE,
            why="whether the policy observes the base linear velocity (3 more inputs)",
        ),
    )
    """Give the policy the base linear velocity (base frame, m/s; 3 values after the
    angular-velocity history). The report's policy sees none (the critic always does);
    on hardware it would come from a state estimator."""
    gravity_m_s2: float = 1.62
    """Lunar gravity magnitude (along -z)."""
    fall_tilt_rad: float = 1.2
    """Terminate when the base tilts more than this from upright."""
    fall_height_m: float = 0.04
    """Terminate when the base centre is below this height above the ground."""
    max_base_speed_m_s: float = 8.0
    """Above this base speed the state counts as diverged (reset, counted in the log)."""
    max_joint_speed_rad_s: float = 100.0
    """Above this joint speed the state counts as diverged."""
