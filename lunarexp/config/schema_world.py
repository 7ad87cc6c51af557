"""Config sections of the simulated world: the robot, the contact model, the MuJoCo solver
settings and the terrain (typed; every field documented where declared, units in names)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from lunarexp.config.roles import HASHED_UNLESS_DEFAULT, TRAINING_ONLY, role


class ContactKind(str, Enum):
    rigid = "rigid"
    rft = "rft"
    rft3d = "rft3d"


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
    """Foot-ground contact model: MuJoCo rigid Coulomb contact, or granular RFT (Li's planar
    model or 3D-RFT)."""

    name: str = "rigid"
    kind: ContactKind = ContactKind.rigid
    """rigid: MuJoCo contact on sphere feet; rft: Li's planar resistive force theory on a foot
    mesh; rft3d: 3D-RFT (Agarwal et al.) on the same mesh and soil layer."""
    physics_hz: float = 400.0
    """Physics rate (report: 400 rigid, 800 soft). Must be a multiple of env.control_hz."""
    friction: FrictionConfig = field(default_factory=FrictionConfig)
    zeta: float = 2.1e5
    """RFT stress density, N/m^3: alpha_z of the medium for a horizontal plate pushed
    straight down, i.e. vertical stress (Pa) per metre of depth. For rft3d it is the 3D-RFT
    media scale xi_n (vertical stress 0.876 xi_n per metre under a plate pushed straight
    down; lunarexp.contact.rft3d). docs/rft.md derives each preset's value.
    Must be > 0 and finite (unused for rigid)."""
    zeta_range: list[float] | None = None
    """If set, [lo, hi]: zeta drawn log-uniformly per environment at each reset."""
    soil_depth_m: float = 0.05
    """Depth of the RFT soil layer above the rigid fallback ground (report 0.05 m). Each soft
    preset sets a depth its zeta carries dynamic loads in (derivations in
    docs/rft.md: 0.12 m at 2.08e5, 0.05 m at 2.15e7); a foot that reaches the ground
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
    train_rate_fraction: float = field(
        default=1.0,
        metadata=role(
            HASHED_UNLESS_DEFAULT,
            TRAINING_ONLY,
            why="the training physics rate: an evaluation runs at contact.physics_hz",
        ),
    )
    """Training's physics rate as a fraction of ``contact.physics_hz``, the same for both
    contact models; evaluation always runs at ``contact.physics_hz`` (docs/speed.md,
    "Training physics rate"). In (0, 1], and the training rate a whole multiple of
    ``env.control_hz``."""


def training_physics_hz(cfg) -> float:
    """The physics rate a run trains at, Hz: ``physics.train_rate_fraction`` x
    ``contact.physics_hz`` (the rate every evaluation runs at)."""
    fraction = float(cfg.physics.get("train_rate_fraction", 1.0))
    return fraction * float(cfg.contact.physics_hz)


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
