"""Typed configuration of a lunarexp run, registered in Hydra's ConfigStore.

Every field is documented where it is declared. Units are in the names (``_m``, ``_kg``,
``_hz``, ``_nm``). Angles are radians unless the name says ``_deg``. The YAML presets under
``conf/`` fill these dataclasses; ``lunarexp.config.validate`` checks the values that the
types alone cannot (ranges, finiteness, known reward names) before any work starts.

Iteration counts in ``curriculum`` are written at the report's scale
(``curriculum.reference_iterations`` = 2000 PPO iterations) and scaled to the preset's
``scale.iterations`` at run time, so one curriculum serves smoke, quick and paper runs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from omegaconf import MISSING


class ContactKind(str, Enum):
    rigid = "rigid"
    rft = "rft"


class TerrainKind(str, Enum):
    flat = "flat"
    perlin = "perlin"


class FrictionMapping(str, Enum):
    """How the report's static/dynamic Coulomb pair maps onto MuJoCo's single coefficient.

    MuJoCo's soft-constraint contact has one sliding coefficient per contact
    (docs/conventions.md, "Friction mapping"). ``dynamic``: use mu_dynamic = factor x
    mu_static (floored at ``dynamic_min``) — the coefficient that governs a sliding foot,
    which is what slips on regolith; ``static``: use mu_static; ``mean``: their mean.
    """

    dynamic = "dynamic"
    static = "static"
    mean = "mean"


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


class Solver(str, Enum):
    """MuJoCo's constraint solver (``mjtSolver``): ``newton`` (MuJoCo's default, the
    report's), ``cg`` (conjugate gradient) or ``pgs`` (projected Gauss-Seidel on the dual)."""

    newton = "newton"
    cg = "cg"
    pgs = "pgs"


class FrictionCone(str, Enum):
    """MuJoCo's friction cone (``mjtCone``): ``pyramidal`` (MuJoCo's default, the report's)
    or ``elliptic``."""

    pyramidal = "pyramidal"
    elliptic = "elliptic"


class CollisionSet(str, Enum):
    """Which robot geoms MuJoCo collides with the ground.

    ``all`` (the report's): the base box, the thigh and shank capsules and the feet.
    ``feet``: the feet only. The episode ends as soon as a base, thigh or shank geom is at or
    below the surface (lunarexp.envs.termination, a geometric test that does not read
    MuJoCo's contacts), so while an episode runs those geoms have no contacts to resolve and
    the two sets give the same simulation; they differ only in the step an episode ends.
    """

    all = "all"
    feet = "feet"


@dataclass
class RobotConfig:
    """Arachnid (hip-yaw) quadruped analogous to Magnecko, as in the report.

    Legs are radially symmetric, placed at 45, 135, 225 and 315 degrees about the base's
    vertical axis (fl, rl, rr, fr). Each leg: hip yaw (about base z), hip pitch, knee, then a
    spherical foot. Joint angles: yaw positive counter-clockwise seen from above; pitch and
    knee positive lift the link above the horizontal (rotation about the leg's tangential
    axis pointing counter-clockwise).
    """

    name: str = "magnecko_like"
    base_mass_kg: float = 4.5
    """Base box mass, uniform density (report)."""
    base_size_m: list[float] = field(default_factory=lambda: [0.30, 0.30, 0.10])
    """Full side lengths of the base box (x, y, z). Magnecko-like proportions (estimate)."""
    hip_radius_m: float = 0.17
    """Horizontal distance from the base centre to each hip-yaw axis."""
    yaw_link_m: float = 0.06
    """Length of the link from the hip-yaw axis to the hip-pitch axis."""
    thigh_m: float = 0.22
    """Hip-pitch axis to knee axis."""
    shank_m: float = 0.24
    """Knee axis to foot centre."""
    link_density_kg_m: float = 0.2
    """Aluminium tube links, mass per length (report)."""
    link_radius_m: float = 0.012
    """Tube radius, for inertia and collision of the link capsules."""
    motor_mass_kg: float = 0.7
    """Maxon DT50M actuator mass placed at each joint's body. The report gives no datasheet
    figure; 0.7 kg is what closes the report's 13.5 kg total: 4.5 kg base + 12 x 0.7 kg
    motors + 0.416 kg links (0.2 kg/m x 2.08 m) + 4 x 0.046 kg feet = 13.5 kg
    (tests/robot checks the built model)."""
    motor_radius_m: float = 0.03
    """Radius of the motor cylinder (inertia of the motor mass, solid cylinder)."""
    rotor_inertia_kg_m2: float = 1.0e-5
    """Rotor inertia of the DT50M on the motor side (estimate for a 50 mm outrunner). The
    joint's reflected inertia, ``armature = rotor_inertia x gear_ratio^2``, is written to
    MuJoCo's joint armature."""
    gear_ratio: float = 18.0
    """DT50M gear ratio N (report's motor table)."""
    foot_radius_m: float = 0.03
    """Sphere foot radius (rigid) and hemisphere mesh radius (soft)."""
    foot_mass_kg: float = 0.046
    """Foot mass (sphere or hemisphere shell)."""
    default_q: list[float] = field(default_factory=lambda: [0.0, 0.4, -1.8])
    """Default (yaw, pitch, knee) of every leg, rad; q* = action_scale x a + default_q."""
    q_min: list[float] = field(default_factory=lambda: [-0.9, -0.6, -2.7])
    """Lower joint limits (yaw, pitch, knee), rad."""
    q_max: list[float] = field(default_factory=lambda: [0.9, 1.6, 0.0])
    """Upper joint limits (yaw, pitch, knee), rad."""
    torque_limit_nm: float = 10.0
    """Actuator torque limit, |tau| <= this, Nm (DT50M peak at the output; estimate)."""
    kp_nm_rad: float = 30.0
    """PD position gain of the joint controller (MuJoCo position actuator)."""
    kd_nm_s_rad: float = 0.8
    """PD damping gain."""
    joint_damping_nm_s_rad: float = 0.02
    """Passive viscous joint damping (bearing and gear friction), small."""
    spawn_height_m: float = 0.0
    """Base height above ground at reset; 0 = computed from the default pose so the feet
    just touch the (soil) surface."""


@dataclass
class FrictionConfig:
    """Per-environment Coulomb friction randomization for rigid contact (report)."""

    static_range: list[float] = field(default_factory=lambda: [0.3, 1.0])
    """Static coefficient, uniform per environment."""
    dynamic_factor_range: list[float] = field(default_factory=lambda: [0.3, 1.1])
    """Dynamic = factor x static, factor uniform per environment."""
    dynamic_min: float = 0.1
    """Floor of the dynamic coefficient."""
    mapping: FrictionMapping = FrictionMapping.dynamic
    """Which coefficient MuJoCo's single sliding friction takes; see FrictionMapping."""
    soft_fallback: float = 0.3
    """Friction of the rigid fallback ground under the soil layer (report: 0.3)."""


@dataclass
class ContactConfig:
    """Foot-ground contact model: MuJoCo rigid Coulomb contact, or granular RFT."""

    name: str = "rigid"
    kind: ContactKind = ContactKind.rigid
    """rigid: MuJoCo contact on sphere feet; rft: resistive force theory on a foot mesh."""
    physics_hz: float = 400.0
    """Physics rate (report: 400 rigid, 800 soft). Must be a multiple of env.control_hz."""
    friction: FrictionConfig = field(default_factory=FrictionConfig)
    zeta: float = 2.1e5
    """RFT stress density, N/m^3: alpha_z of the medium for a horizontal plate pushed
    straight down, i.e. vertical stress (Pa) per metre of depth. See conf/contact/*.yaml for
    the derivation of each preset. Must be > 0 and finite (unused for rigid)."""
    zeta_range: list[float] | None = None
    """If set, [lo, hi]: zeta drawn log-uniformly per environment at each reset."""
    soil_depth_m: float = 0.05
    """Depth of the RFT soil layer above the rigid fallback ground (report 0.05 m). Each soft
    preset sets a depth its zeta carries dynamic loads in (derivations in
    conf/contact/*.yaml: 0.12 m at 2.08e5, 0.05 m at 2.15e7); a foot that reaches the ground
    under it is flagged ``bottomed`` in evaluation."""
    foot_mesh: str | None = None
    """Path of a foot mesh file (any format trimesh reads), foot frame with its origin at
    the foot centre; None = built-in hemisphere of robot.foot_radius_m."""
    foot_faces: int = 688
    """Faces of the built-in hemisphere (report: 688)."""
    v_static_m_s: float = 0.05
    """RFT rest state: a foot in the soil moving slower than this, m/s, is held by a stick
    anchor, its force capped by RFT's yield force at its depth (lunarexp.contact.rest);
    faster, it gets Li's RFT for its motion. 0: pure RFT (a resting foot has no support)."""
    stick_stiffness_n_m: float = 5.0e4
    """RFT rest state: stiffness of the spring holding a resting foot at its anchor, N/m (the
    rest state's regularisation; explicit stability bound in lunarexp.contact.rest)."""
    stick_damping_n_s_m: float = 20.0
    """RFT rest state: damping of that spring, N s/m."""
    max_force_n: float = 218.7
    """Per-foot RFT force cap, N: 10 x the robot's lunar weight (stability bound against the
    report's launches on slopes; see lunarexp.contact.rft). Depth is also clipped at
    soil_depth_m, below which the rigid fallback ground carries the foot."""
    contact_force_threshold_n: float = 0.27
    """Gait analysis: a foot is in stance when its vertical ground force exceeds this
    (default 5 % of the per-foot static load 13.5 x 1.62 / 4 = 5.47 N)."""


@dataclass
class PhysicsConfig:
    """MuJoCo solver settings and collision pairs, for both contact models (the physics
    rate is ``contact.physics_hz``: each contact model has its own). Defaults are MuJoCo's,
    which the report used; ``conf/physics/*.yaml`` names each departure's measured reason."""

    name: str = "report"
    solver: Solver = Solver.newton
    """Constraint solver (see Solver)."""
    iterations: int = 100
    """Most solver iterations per physics step (MuJoCo ``opt.iterations``); the solver stops
    earlier at MuJoCo's default tolerance 1e-8."""
    ls_iterations: int = 50
    """Most line-search iterations per solver iteration (newton, cg; ``opt.ls_iterations``)."""
    cone: FrictionCone = FrictionCone.pyramidal
    """Friction cone of the contacts (see FrictionCone)."""
    collide: CollisionSet = CollisionSet.all
    """Robot geoms that collide with the ground (see CollisionSet)."""


@dataclass
class TerrainConfig:
    """Ground geometry. Perlin terrain is a MuJoCo heightfield of tiles whose amplitude
    the terrain curriculum sets (difficulty 0..1 -> amplitude 0..max_height_m)."""

    name: str = "flat"
    kind: TerrainKind = TerrainKind.flat
    size_m: float = 24.0
    """Side of the square heightfield, m (perlin only)."""
    resolution_m: float = 0.1
    """Heightfield cell size, m."""
    max_height_m: float = 0.3
    """Peak-to-peak height at difficulty 1."""
    wavelength_m: float = 3.0
    """Dominant Perlin feature size, m (gentle slopes)."""
    octaves: int = 2
    """Perlin octaves (each halves wavelength and amplitude)."""
    seed: int = 0
    """Terrain noise seed (offset by the run seed)."""
    difficulty: float = 0.0
    """Initial difficulty in [0, 1]; the curriculum raises it during training."""
    uniform_amplitude: bool = False
    """False (training): tile row r (from -y) scales the relief by (r + 1) / rows, so one
    terrain holds several difficulties. True (evaluation sets it): one amplitude everywhere,
    difficulty d giving d x max_height_m peak to peak on the whole field."""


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
    terrain_start_soft: int = 1100
    """...and here for RFT contact."""
    terrain_update_every: int = 50
    """Terrain is regenerated every this many iterations."""
    terrain_difficulty_per_iteration: float = 0.75e-3
    """Difficulty rise per (report-scale) iteration after the start."""
    transfer_iteration: int = 800
    """A soft run starts from its rigid twin's checkpoint at this iteration."""
    soft_count: SoftIterationCount = SoftIterationCount.continue_twin
    """Where the transferred soft run's own count starts (see SoftIterationCount):
    continue_twin (default: same PPO iteration budget for both models) or from_zero (the
    report's reading)."""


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
    """Mirror symmetries of the robot for rsl-rl's symmetry extension: any of
    ``left_right``, ``front_back`` (lunarexp.robot.symmetry); empty: off (report)."""
    symmetry_augmentation: bool = True
    """With ``symmetry``: append the mirror images of every sample to each mini-batch."""
    symmetry_mirror_loss_coeff: float = 0.0
    """With ``symmetry``: weight of the mirror loss (policy vs its mirrored self); 0 logs
    it without training on it."""


@dataclass
class ScaleConfig:
    """How much compute a run spends: smoke (CI), quick (one machine), paper (cluster)."""

    name: str = "smoke"
    num_envs: int = 16
    """Parallel environments (>= 1)."""
    iterations: int = 4
    """PPO iterations (>= 0; 0 evaluates the untrained policy)."""
    eval_traversals: int = 2
    """Traversals per evaluation scenario (report: 100)."""
    eval_duration_scale: float = 1.0
    """Multiplies each scenario's duration (and so its distance); 1 = the report's."""
    transfer_iteration: int | None = None
    """Absolute override of the scaled curriculum.transfer_iteration."""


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


@dataclass
class DBConfig:
    """Results database. Run-irrelevant: not part of the config hash."""

    name: str = "sqlite"
    url: str = "sqlite:///results/lunarexp.db"
    """SQLAlchemy URL. A relative SQLite path is taken from the directory lunarexp starts in."""


@dataclass
class EnvConfig:
    """Task settings shared by both contact models (report)."""

    control_hz: float = 50.0
    episode_s: float = 20.0
    action_scale: float = 0.3
    """q* = action_scale x a + q_default."""
    command_resample_s: float = 10.0
    cmd_vx_range: list[float] = field(default_factory=lambda: [-1.0, 1.0])
    cmd_vy_range: list[float] = field(default_factory=lambda: [-1.0, 1.0])
    cmd_yaw_rate_range: list[float] = field(default_factory=lambda: [-0.75, 0.75])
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


@dataclass
class RuntimeConfig:
    """Threads. Run-irrelevant: not part of the config hash."""

    sim_threads: int = 0
    """MuJoCo Batch threads (0 = all cores)."""
    torch_threads: int = 0
    """torch intra-op threads (0 = all cores)."""
    progress: bool = True
    """Show progress bars."""


@dataclass
class Config:
    """A whole run: composition of the groups plus run keys."""

    seed: int = 0
    """Seeds numpy, torch, commands, friction and terrain; a seed fixes a run on CPU."""
    force: bool = False
    """Re-run even if a completed run with the same config hash exists."""
    results_dir: str = "results"
    """Artifact root (checkpoints, TensorBoard, plots); run-irrelevant."""
    robot: RobotConfig = field(default_factory=RobotConfig)
    contact: ContactConfig = field(default_factory=ContactConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    scale: ScaleConfig = field(default_factory=ScaleConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    db: DBConfig = field(default_factory=DBConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    runtime: RuntimeConfig = field(default_factory=RuntimeConfig)


#: Keys left out of the config hash: where results go and how fast they are made, not what.
RUN_IRRELEVANT_KEYS: tuple[str, ...] = ("db", "force", "results_dir", "runtime", "defaults")


def register_configs() -> None:
    """Register ``lunarexp_schema``, the typed base that conf/config.yaml extends: every
    preset merges into it, so an unknown key or a value of the wrong type stops composition
    with Hydra's error naming the key."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="lunarexp_schema", node=Config)
