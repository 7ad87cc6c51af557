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

from hydra.core.config_store import ConfigStore

from lunarexp.config import roles
from lunarexp.config.roles import (
    HASHED_UNLESS_DEFAULT,
    POLICY_INTERFACE,
    TRAINING_ONLY,
    UNHASHED,
    field_default,
    keys_with,
    role,
)
from lunarexp.config.schema_evaluation import (  # noqa: F401  (re-exported: the schema's public names)
    EvalConfig,
    PowerSampling,
    ScenarioConfig,
    StanceConfig,
)
from lunarexp.config.schema_learning import (  # noqa: F401  (re-exported: the schema's public names)
    CurriculumConfig,
    EnvConfig,
    Mirror,
    PPOConfig,
    RewardConfig,
    ScaleConfig,
    SoftIterationCount,
)
from lunarexp.config.schema_world import (  # noqa: F401  (re-exported: the schema's public names)
    CollisionSet,
    ContactConfig,
    ContactKind,
    FrictionCone,
    FrictionConfig,
    FrictionMapping,
    PhysicsConfig,
    RobotConfig,
    Solver,
    TerrainConfig,
    TerrainKind,
    training_physics_hz,
)

DEFAULT_RESULTS_DIR = "results"
"""The default ``results_dir`` (and folder of the default SQLite database), relative to the
directory lunarexp starts in."""


DEFAULT_DB_URL = "sqlite:///results/lunarexp.db"
"""The default database of every command (``db.url`` of ``lunarexp``, ``--db`` of the
others)."""


@dataclass
class DBConfig:
    """Results database. Run-irrelevant: not part of the config hash."""

    name: str = "sqlite"
    url: str = DEFAULT_DB_URL
    """SQLAlchemy URL. A relative SQLite path is taken from the directory lunarexp starts in."""
    create_dirs: bool = False
    """Create the missing folder of a SQLite ``url``. Off, such a URL is refused (a mistyped
    path would start a new, empty database); the default folder ``results/`` is created
    either way."""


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
    force: bool = field(default=False, metadata=role(UNHASHED, why="how to run, not what"))
    """Re-run even if a completed run with the same config hash exists."""
    results_dir: str = field(
        default=DEFAULT_RESULTS_DIR, metadata=role(UNHASHED, why="where artifacts go")
    )
    """Artifact root (checkpoints, TensorBoard, plots); run-irrelevant. Each database's runs
    get a folder of their own under it (``lunarexp.db.location.artifact_root``)."""
    robot: RobotConfig = field(
        default_factory=RobotConfig,
        metadata=role(
            POLICY_INTERFACE,
            why="the robot the policy was trained on (its joints, links, default pose, "
            "limits and PD gains: the observed q, qdot and the joint targets are in its terms)",
        ),
    )
    contact: ContactConfig = field(default_factory=ContactConfig)
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    reward: RewardConfig = field(
        default_factory=RewardConfig,
        metadata=role(
            TRAINING_ONLY,
            why="reward settings: an evaluation records no rewards, and the gait clock they "
            "switch on (gait_phase) is part of what the policy observes",
        ),
    )
    curriculum: CurriculumConfig = field(
        default_factory=CurriculumConfig,
        metadata=role(
            TRAINING_ONLY, why="curricula: an evaluation runs at the end of every curriculum"
        ),
    )
    ppo: PPOConfig = field(
        default_factory=PPOConfig,
        metadata=role(
            TRAINING_ONLY,
            why="PPO settings: the actor is restored from the run's checkpoint as it was trained",
        ),
    )
    scale: ScaleConfig = field(default_factory=ScaleConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    db: DBConfig = field(
        default_factory=DBConfig, metadata=role(UNHASHED, why="where results are recorded")
    )
    env: EnvConfig = field(default_factory=EnvConfig)
    runtime: RuntimeConfig = field(
        default_factory=RuntimeConfig, metadata=role(UNHASHED, why="how fast, not what")
    )


#: Keys left out of the config hash (their role ``UNHASHED``, lunarexp.config.roles), and
#: Hydra's ``defaults`` list, which a resolved config may still carry.
RUN_IRRELEVANT_KEYS: tuple[str, ...] = (*keys_with(Config, UNHASHED), "defaults")

#: Keys left out of the config hash while they hold their default (role
#: ``HASHED_UNLESS_DEFAULT``): every run recorded before them keeps its hash.
HASH_OMITTED_AT_DEFAULT: dict[str, object] = {
    key: field_default(Config, key) for key in keys_with(Config, HASHED_UNLESS_DEFAULT)
}

#: Key (a section, or one key) -> why: what the policy sees and does; an evaluation may
#: not change it, and a checkpoint records it (lunarexp.evaluate.cross, train.checkpoints).
POLICY_INTERFACE_KEYS: dict[str, str] = keys_with(Config, POLICY_INTERFACE)

#: Key (a section, or one key) -> why: only training reads it; refused as an evaluation
#: override (lunarexp.evaluate.cross).
TRAINING_ONLY_KEYS: dict[str, str] = keys_with(Config, TRAINING_ONLY)

#: Keys only a granular run's training reads; the rigid twin takes its scale preset's
#: values (lunarexp.pipeline.twin_config, lunarexp.report.experiments).
GRANULAR_ONLY_KEYS: tuple[str, ...] = tuple(keys_with(Config, roles.GRANULAR_ONLY))

#: The speed draw of the training commands: granular-only with ``env.cmd_speed_soil_only``.
SOIL_SPEED_KEYS: tuple[str, ...] = tuple(keys_with(Config, roles.SOIL_SPEED))


def register_configs() -> None:
    """Register ``lunarexp_schema``, the typed base that conf/config.yaml extends: every
    preset merges into it, so an unknown key or a value of the wrong type stops composition
    with Hydra's error naming the key."""
    ConfigStore.instance().store(name="lunarexp_schema", node=Config)
