"""A study definition: arms, seeds, evaluation grounds and traversal counts in one config.

A study is a Hydra config under ``studies/`` (``studies/rigid_vs_soil.yaml``) composed onto
the typed :class:`StudyConfig`. Each *arm* is a list of ``lunarexp`` run overrides; an arm
trains once per seed of its seed list, at the study's scale, with the study's traversal
count; every arm of ``evaluated_arms`` is then evaluated on every ground of ``grounds``
(``lunarexp-eval``'s machinery). :func:`plan` turns a study into the run configs it needs;
each is a run like any other, found in the database by its config hash.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.errors import HydraException
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from lunarexp.config import ConfigError, compose, config_hash

STUDY_DIR = Path(__file__).resolve().parents[2] / "studies"
"""The repository's study definitions (``studies/<name>.yaml``)."""

DEFAULT_STUDY = "rigid_vs_soil"


@dataclass
class ArmConfig:
    """One arm: a recipe trained once per seed."""

    overrides: list[str] = field(default_factory=list)
    """``lunarexp`` overrides that make the arm, applied after the study's scale, its
    ``run_overrides`` and its traversal count (``contact=soft``,
    ``env.policy_sees_base_linvel=false``)."""
    variant: bool = False
    """Trained on ``variant_seeds`` instead of ``seeds``."""
    about: str = ""
    """What the arm is, in a line (shown in the status table)."""


@dataclass
class EffectRoles:
    """Which arms and grounds the effects compare (lunarexp.study.effects)."""

    rigid_arm: str = "R"
    """The rigid policy: the twin of the soil arms."""
    budget_arm: str = "R_plus"
    """The budget-matched rigid control: the soil phase trained on rigid ground."""
    soil_arms: dict[str, str] = field(default_factory=dict)
    """Soil-trained arm -> the ground it was trained on (its home evaluation's contact)."""
    variant_pairs: dict[str, str] = field(default_factory=dict)
    """Soil variant arm -> the rigid arm the report's comparison sets it against."""
    rigid_ground: str = "rigid"
    """The ground every soil ground is compared with."""
    zeta_grounds: list[str] = field(default_factory=lambda: ["soft", "soft_report"])
    """[low zeta ground, high zeta ground] of the zeta effect."""


@dataclass
class StudyConfig:
    """A whole study (fields documented where declared; the preset: studies/*.yaml)."""

    name: str = DEFAULT_STUDY
    scale: str = "quick"
    """The run scale preset every arm trains at (``scale=<this>``)."""
    seeds: list[int] = field(default_factory=list)
    """Seeds of the main arms."""
    variant_seeds: list[int] = field(default_factory=list)
    """Seeds of the arms marked ``variant``."""
    traversals: int = 20
    """Traversals per evaluation scenario of every evaluation (``scale.eval_traversals``)."""
    run_overrides: list[str] = field(default_factory=list)
    """``lunarexp`` overrides for every arm, after ``scale`` (``runtime.sim_threads=2``,
    smaller sizes in tests)."""
    arms: dict[str, ArmConfig] = field(default_factory=dict)
    only_arms: list[str] | None = None
    """Train, evaluate and compare only these arms (null: all)."""
    grounds: list[str] = field(default_factory=list)
    """Contact presets every evaluated arm walks on (its home ground among them is its
    home evaluation)."""
    evaluated_arms: list[str] = field(default_factory=list)
    """Arms evaluated on every ground; the others only on their home ground."""
    effects: EffectRoles = field(default_factory=EffectRoles)


ConfigStore.instance().store(name="study_schema", node=StudyConfig)


@dataclass(frozen=True)
class PlannedRun:
    """One run a study needs: an arm at one seed, with its composed config."""

    arm: str
    seed: int
    overrides: tuple[str, ...]
    cfg: DictConfig

    @property
    def config_hash(self) -> str:
        """The run's key in the database."""
        return config_hash(self.cfg)


def load_study(
    name: str = DEFAULT_STUDY, overrides: list[str] | None = None, study_dir: Path = STUDY_DIR
) -> StudyConfig:
    """Compose ``<study_dir>/<name>.yaml`` with Hydra ``overrides`` (``seeds=[10,11]``,
    ``only_arms=[R,S]``) and check it; raises ConfigError naming the key."""
    path = Path(study_dir)
    if not (path / f"{name}.yaml").is_file():
        known = ", ".join(sorted(p.stem for p in path.glob("*.yaml"))) or "none"
        raise ConfigError(f"--study {name}: no {path / (name + '.yaml')} (studies: {known})")
    try:
        with initialize_config_dir(config_dir=str(path.resolve()), version_base="1.3"):
            cfg = hydra_compose(config_name=name, overrides=list(overrides or []))
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(f"study {name}: {str(exc).strip().splitlines()[0]}") from exc
    study = OmegaConf.to_object(cfg)
    assert isinstance(study, StudyConfig)
    check_study(study)
    return study


def check_study(study: StudyConfig) -> None:
    """Raise ConfigError naming every key that names an arm or a seed list wrongly."""
    problems = []
    arms = set(study.arms)
    named = {
        "only_arms": study.only_arms or [],
        "evaluated_arms": study.evaluated_arms,
        "effects.soil_arms": list(study.effects.soil_arms),
        "effects.variant_pairs": [
            *study.effects.variant_pairs,
            *study.effects.variant_pairs.values(),
        ],
        "effects.rigid_arm": [study.effects.rigid_arm],
        "effects.budget_arm": [study.effects.budget_arm],
    }
    for key, names in named.items():
        unknown = sorted(set(names) - arms)
        if unknown:
            problems.append(f"{key}: no arm {', '.join(unknown)} (arms: {', '.join(study.arms)})")
    for key, seeds in (("seeds", study.seeds), ("variant_seeds", study.variant_seeds)):
        if len(set(seeds)) != len(seeds) or any(s < 0 for s in seeds):
            problems.append(f"{key} = {seeds}: must be distinct integers >= 0")
    if study.traversals < 1:
        problems.append(f"traversals = {study.traversals}: must be >= 1")
    if len(study.effects.zeta_grounds) != 2:
        problems.append(
            f"effects.zeta_grounds = {study.effects.zeta_grounds}: must be "
            "[low zeta ground, high zeta ground]"
        )
    if problems:
        raise ConfigError(f"study {study.name}: " + "; ".join(problems))


def enabled_arms(study: StudyConfig) -> list[str]:
    """The arms the study trains, in definition order (``only_arms`` where set)."""
    return [a for a in study.arms if study.only_arms is None or a in study.only_arms]


def arm_seeds(study: StudyConfig, arm: str) -> list[int]:
    """The seeds ``arm`` trains at."""
    return list(study.variant_seeds if study.arms[arm].variant else study.seeds)


def run_overrides(study: StudyConfig, arm: str, seed: int) -> list[str]:
    """The ``lunarexp`` overrides of ``arm`` at ``seed``: scale, the study's run overrides,
    the traversal count, the arm's own, the seed."""
    return [
        f"scale={study.scale}",
        *study.run_overrides,
        f"scale.eval_traversals={study.traversals}",
        *study.arms[arm].overrides,
        f"seed={seed}",
    ]


def plan(study: StudyConfig, extra: list[str] | None = None) -> list[PlannedRun]:
    """Every run the study needs, arm by arm in definition order, each composed and
    validated (``extra``: run-irrelevant overrides such as ``db.url``, applied last)."""
    runs = []
    for arm in enabled_arms(study):
        for seed in arm_seeds(study, arm):
            overrides = (*run_overrides(study, arm, seed), *(extra or []))
            try:
                cfg = compose(list(overrides))
            except (HydraException, OmegaConfBaseException) as exc:
                raise ConfigError(f"arm {arm}: {str(exc).strip().splitlines()[0]}") from exc
            except ConfigError as exc:
                raise ConfigError(f"arm {arm}: {exc}") from exc
            runs.append(PlannedRun(arm, seed, tuple(overrides), cfg))
    return runs


def evaluation_cells(study: StudyConfig) -> list[tuple[str, int, str]]:
    """Every (arm, seed, ground) the study evaluates beyond the home evaluations."""
    enabled = enabled_arms(study)
    return [
        (arm, seed, ground)
        for arm in study.evaluated_arms
        if arm in enabled
        for seed in arm_seeds(study, arm)
        for ground in study.grounds
    ]
