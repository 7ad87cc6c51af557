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
    force: bool = False
    """Re-run even if a completed run with the same config hash exists."""
    results_dir: str = DEFAULT_RESULTS_DIR
    """Artifact root (checkpoints, TensorBoard, plots); run-irrelevant. Each database's runs
    get a folder of their own under it (``lunarexp.db.location.artifact_root``)."""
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

#: Keys added after runs were recorded, left out of the config hash while they hold this
#: default: every run recorded before keeps its hash (and stays served from the database).
HASH_OMITTED_AT_DEFAULT: dict[str, object] = {
    "curriculum.soil_phase_on_rigid": False,
    "physics.train_rate_fraction": 1.0,
}


def register_configs() -> None:
    """Register ``lunarexp_schema``, the typed base that conf/config.yaml extends: every
    preset merges into it, so an unknown key or a value of the wrong type stops composition
    with Hydra's error naming the key."""
    ConfigStore.instance().store(name="lunarexp_schema", node=Config)
