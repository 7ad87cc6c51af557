"""Start-up validation: the checks the schema's types cannot express.

Each failure names the key and what is allowed; all failures are reported at once.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from lunarexp.config.schema_learning import Mirror
from lunarexp.rewards.terms import CLOCK_TERMS, TERMS, gait_clock_hz, term_param_problems


class ConfigError(ValueError):
    """A config value is not allowed. The message names every offending key."""


class InputError(ConfigError):
    """A file, folder or database a run needs is missing or unusable (an expected error:
    the CLI prints its one-line message and exits with status 2). Checked before any work
    by :mod:`lunarexp.preflight`; raised from here so that modules below it (checkpoints)
    can raise it too."""


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


class _Checker:
    def __init__(self, cfg: DictConfig):
        self.cfg = cfg
        self.problems: list[str] = []

    def get(self, key: str) -> Any:
        return OmegaConf.select(self.cfg, key)

    def check(self, key: str, ok: Callable[[Any], bool], allowed: str) -> None:
        value = self.get(key)
        try:
            good = ok(value)
        except (TypeError, ValueError):
            good = False
        if not good:
            self.problems.append(f"{key} = {value!r}: must be {allowed}")

    def positive(self, *keys: str) -> None:
        for key in keys:
            self.check(key, lambda v: _finite(v) and v > 0, "> 0 and finite")

    def nonneg(self, *keys: str) -> None:
        for key in keys:
            self.check(key, lambda v: _finite(v) and v >= 0, ">= 0 and finite")

    def fraction(self, *keys: str) -> None:
        for key in keys:
            self.check(key, lambda v: _finite(v) and 0 <= v <= 1, "in [0, 1]")

    def interval(self, key: str, lo_min: float = -math.inf) -> None:
        self.check(
            key,
            lambda v: len(v) == 2 and all(_finite(x) for x in v) and lo_min <= v[0] <= v[1],
            f"[lo, hi] with {lo_min} <= lo <= hi, finite"
            if lo_min > -math.inf
            else "[lo, hi] with lo <= hi, finite",
        )


def validate(cfg: DictConfig) -> None:
    """Raise ConfigError listing every invalid value of a composed config."""
    c = _Checker(cfg)
    c.check("seed", lambda v: isinstance(v, int) and v >= 0, "an integer >= 0")
    for check_section in _SECTIONS:
        check_section(c)
    if c.problems:
        if len(c.problems) == 1:
            raise ConfigError(f"invalid lunarexp config: {c.problems[0]}")
        raise ConfigError("invalid lunarexp config:\n  " + "\n  ".join(c.problems))


def _check_robot(c: _Checker) -> None:
    """Robot."""
    c.positive(
        "robot.base_mass_kg",
        "robot.hip_radius_m",
        "robot.yaw_link_m",
        "robot.thigh_m",
        "robot.shank_m",
        "robot.link_density_kg_m",
        "robot.link_radius_m",
        "robot.motor_mass_kg",
        "robot.motor_radius_m",
        "robot.rotor_inertia_kg_m2",
        "robot.gear_ratio",
        "robot.foot_radius_m",
        "robot.foot_mass_kg",
        "robot.torque_limit_nm",
        "robot.kp_nm_rad",
    )
    c.nonneg("robot.kd_nm_s_rad", "robot.joint_damping_nm_s_rad")
    c.check(
        "robot.base_size_m",
        lambda v: len(v) == 3 and all(_finite(x) and x > 0 for x in v),
        "three positive side lengths [x, y, z]",
    )
    for key in ("robot.default_q", "robot.q_min", "robot.q_max"):
        c.check(
            key,
            lambda v: len(v) == 3 and all(_finite(x) for x in v),
            "three finite angles [yaw, pitch, knee] in rad",
        )
    if not c.problems:
        q0, lo, hi = (list(c.get(k)) for k in ("robot.default_q", "robot.q_min", "robot.q_max"))
        if not all(a <= b <= d for a, b, d in zip(lo, q0, hi, strict=True)):
            c.problems.append(
                f"robot.default_q = {q0}: must lie within [robot.q_min, robot.q_max] = [{lo}, {hi}]"
            )


def _check_contact(c: _Checker) -> None:
    """Contact."""
    c.positive(
        "contact.physics_hz",
        "contact.zeta",
        "contact.soil_depth_m",
        "contact.max_force_n",
        "contact.stick_stiffness_n_m",
    )
    c.nonneg(
        "contact.v_static_m_s", "contact.contact_force_threshold_n", "contact.stick_damping_n_s_m"
    )
    c.check("contact.foot_faces", lambda v: isinstance(v, int) and v >= 8, "an integer >= 8")
    c.interval("contact.friction.static_range", lo_min=0.0)
    c.interval("contact.friction.dynamic_factor_range", lo_min=0.0)
    c.positive("contact.friction.dynamic_min", "contact.friction.soft_fallback")
    if c.get("contact.zeta_range") is not None:
        c.check(
            "contact.zeta_range",
            lambda v: len(v) == 2 and all(_finite(x) and x > 0 for x in v) and v[0] <= v[1],
            "null or [lo, hi] with 0 < lo <= hi, finite (N/m^3)",
        )
    mesh = c.get("contact.foot_mesh")
    if mesh is not None and not Path(str(mesh)).expanduser().is_file():
        c.problems.append(f"contact.foot_mesh = {mesh!r}: no such file")
    control_hz, physics_hz = c.get("env.control_hz"), c.get("contact.physics_hz")
    if _finite(control_hz) and _finite(physics_hz) and control_hz > 0 and physics_hz > 0:
        ratio = physics_hz / control_hz
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            c.problems.append(
                f"contact.physics_hz = {physics_hz}: must be a whole multiple of "
                f"env.control_hz = {control_hz}"
            )
        fraction = c.get("physics.train_rate_fraction")
        if not (_finite(fraction) and 0 < fraction <= 1):
            c.problems.append(f"physics.train_rate_fraction = {fraction}: must be in (0, 1]")
        else:
            train_ratio = fraction * physics_hz / control_hz
            if abs(train_ratio - round(train_ratio)) > 1e-9 or round(train_ratio) < 1:
                c.problems.append(
                    f"physics.train_rate_fraction = {fraction}: trains at "
                    f"{fraction * physics_hz:g} Hz, not a whole multiple of env.control_hz = "
                    f"{control_hz} (contact.physics_hz = {physics_hz})"
                )


def _check_physics(c: _Checker) -> None:
    """Physics."""
    for key in ("physics.iterations", "physics.ls_iterations"):
        c.check(
            key,
            lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1,
            "an integer >= 1",
        )


def _check_terrain(c: _Checker) -> None:
    """Terrain."""
    c.positive("terrain.size_m", "terrain.resolution_m", "terrain.wavelength_m")
    c.nonneg("terrain.max_height_m")
    c.check("terrain.octaves", lambda v: isinstance(v, int) and 1 <= v <= 8, "an integer in [1, 8]")
    c.fraction("terrain.difficulty")


def _check_reward(c: _Checker) -> None:
    """Reward: names are checked against the registry of terms."""
    weights = c.get("reward.weights") or {}
    known = ", ".join(sorted(TERMS))
    for name, w in weights.items():
        if name not in TERMS:
            c.problems.append(f"reward.weights.{name}: unknown reward term (known: {known})")
        elif not _finite(w):
            c.problems.append(f"reward.weights.{name} = {w!r}: must be finite")
    for name in c.get("reward.smoothing") or []:
        if name not in TERMS:
            c.problems.append(f"reward.smoothing: unknown reward term {name!r} (known: {known})")
    for name, params in (c.get("reward.params") or {}).items():
        c.problems.extend(term_param_problems(name, dict(params)))
    if gait_clock_hz(c.get("reward")) == 0:
        for name in CLOCK_TERMS:
            if _finite(weights.get(name, 0.0)) and float(weights.get(name, 0.0)) != 0.0:
                c.problems.append(
                    f"reward.weights.{name}: reads the gait clock, which runs "
                    "only with reward.weights.gait_phase nonzero"
                )


def _check_curriculum(c: _Checker) -> None:
    """Curriculum."""
    c.check(
        "curriculum.reference_iterations",
        lambda v: isinstance(v, int) and v >= 1,
        "an integer >= 1",
    )
    for key in (
        "smoothing_off_iterations",
        "smoothing_ramp_iterations",
        "terrain_start_rigid",
        "terrain_start_soft",
        "transfer_iteration",
    ):
        c.check(f"curriculum.{key}", lambda v: isinstance(v, int) and v >= 0, "an integer >= 0")
    c.check(
        "curriculum.terrain_update_every",
        lambda v: isinstance(v, int) and v >= 1,
        "an integer >= 1",
    )
    c.nonneg("curriculum.terrain_difficulty_per_iteration")


def _check_ppo(c: _Checker) -> None:
    """Ppo."""
    for key in ("ppo.actor_hidden_dims", "ppo.critic_hidden_dims"):
        c.check(
            key,
            lambda v: len(v) >= 1 and all(isinstance(x, int) and x >= 1 for x in v),
            "a non-empty list of positive layer widths",
        )
    c.check(
        "ppo.activation",
        lambda v: v in {"elu", "relu", "tanh", "selu", "lrelu"},
        "one of elu, relu, tanh, selu, lrelu",
    )
    c.check("ppo.schedule", lambda v: v in {"adaptive", "fixed"}, "adaptive or fixed")
    c.positive(
        "ppo.init_std", "ppo.learning_rate", "ppo.clip_param", "ppo.max_grad_norm", "ppo.desired_kl"
    )
    c.nonneg("ppo.entropy_coef", "ppo.value_loss_coef", "ppo.symmetry_mirror_loss_coeff")
    mirrors = [m.value for m in Mirror]
    c.check(
        "ppo.symmetry",
        lambda v: all(m in mirrors for m in v) and len(set(v)) == len(v),
        f"a list of distinct mirrors among {', '.join(mirrors)}",
    )
    # A mirrored trot is the same trot half a cycle on; the mirror maps know the report's
    # observations only and would leave the gait clock's phase where it is.
    clock = gait_clock_hz(c.get("reward")) > 0
    c.check(
        "ppo.symmetry",
        lambda v: not (clock and len(v)),
        "empty with the gait clock on (reward.weights.gait_phase): the mirrors do not "
        "shift its phase",
    )
    for key in ("ppo.gamma", "ppo.lam"):
        c.check(key, lambda v: _finite(v) and 0 < v <= 1, "in (0, 1]")
    for key in (
        "ppo.num_mini_batches",
        "ppo.num_learning_epochs",
        "ppo.num_steps_per_env",
        "ppo.save_interval",
    ):
        c.check(key, lambda v: isinstance(v, int) and v >= 1, "an integer >= 1")


def _check_scale(c: _Checker) -> None:
    """Scale."""
    c.check("scale.num_envs", lambda v: isinstance(v, int) and v >= 1, "an integer >= 1")
    c.check(
        "scale.iterations",
        lambda v: isinstance(v, int) and v >= 0,
        "an integer >= 0 (0 evaluates the untrained policy)",
    )
    c.check("scale.eval_traversals", lambda v: isinstance(v, int) and v >= 0, "an integer >= 0")
    c.positive("scale.eval_duration_scale")
    if c.get("scale.transfer_iteration") is not None:
        c.check(
            "scale.transfer_iteration",
            lambda v: isinstance(v, int) and v >= 0,
            "null or an integer >= 0",
        )
    if c.get("scale.soft_iterations") is not None:
        c.check(
            "scale.soft_iterations",
            lambda v: isinstance(v, int) and v >= 0,
            "null or an integer >= 0",
        )
    if _finite(c.get("scale.num_envs")) and _finite(c.get("ppo.num_mini_batches")):
        batch = c.get("scale.num_envs") * c.get("ppo.num_steps_per_env")
        if batch < c.get("ppo.num_mini_batches"):
            c.problems.append(
                f"ppo.num_mini_batches = {c.get('ppo.num_mini_batches')}: must be <= "
                f"scale.num_envs x ppo.num_steps_per_env = {batch}"
            )


def _check_eval(c: _Checker) -> None:
    """Eval."""
    scenarios = c.get("eval.scenarios") or []
    if not scenarios:
        c.problems.append("eval.scenarios: must list at least one scenario")
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        c.problems.append(f"eval.scenarios: names must be unique, got {names}")
    for i, _ in enumerate(scenarios):
        c.positive(f"eval.scenarios.{i}.speed_m_s", f"eval.scenarios.{i}.duration_s")
    c.nonneg("eval.side_fraction_max", "eval.yaw_rate_max_rad_s")
    c.fraction("eval.terrain_difficulty")
    c.nonneg(
        "eval.stance.liftoff_n",
        "eval.stance.min_stance_s",
        "eval.stance.min_swing_s",
        "eval.distance_window_s",
    )
    c.check(
        "eval.stance.touchdown_n",
        lambda v: _finite(v) and v >= c.get("eval.stance.liftoff_n"),
        ">= eval.stance.liftoff_n and finite (hysteresis: touch down above, lift off below)",
    )
    if c.get("eval.friction") is not None:
        c.check(
            "eval.friction",
            lambda v: _finite(v) and v > 0,
            "null (training's randomisation) or a sliding friction > 0, finite",
        )


def _check_env(c: _Checker) -> None:
    """Env."""
    c.positive(
        "env.control_hz",
        "env.episode_s",
        "env.action_scale",
        "env.command_resample_s",
        "env.gravity_m_s2",
        "env.fall_tilt_rad",
        "env.max_base_speed_m_s",
        "env.max_joint_speed_rad_s",
    )
    c.nonneg("env.fall_height_m", "env.command_ramp_s")
    c.check(
        "env.command_ramp_s",
        lambda v: v < c.get("env.episode_s"),
        "shorter than env.episode_s (the command must reach its value in an episode)",
    )
    for key in ("env.cmd_vx_range", "env.cmd_vy_range", "env.cmd_yaw_rate_range"):
        c.interval(key)
    if c.get("env.cmd_speed_max_m_s") is not None:
        c.check(
            "env.cmd_speed_max_m_s",
            lambda v: _finite(v) and v > 0 and _disc_fits(c, v),
            "null (vx and vy drawn independently) or a speed > 0 whose disc lies inside "
            "env.cmd_vx_range and env.cmd_vy_range (each from -speed to +speed or wider)",
        )
    c.fraction("env.cmd_speed_share")
    if c.get("env.cmd_speed_max_m_s") is None:
        c.check(
            "env.cmd_speed_share",
            lambda v: v == 1.0,
            "1 (its default) while env.cmd_speed_max_m_s is null: a share of speed draws "
            "needs the speed they are drawn up to",
        )
        c.check(
            "env.cmd_speed_soil_only",
            lambda v: not v,
            "false (its default) while env.cmd_speed_max_m_s is null: there is no speed "
            "draw to keep to the soil",
        )


def _disc_fits(c: _Checker, speed: float) -> bool:
    """Whether every planar command of at most ``speed`` m/s is inside the vx, vy ranges."""
    try:
        return all(
            float(c.get(key)[0]) <= -speed and float(c.get(key)[1]) >= speed
            for key in ("env.cmd_vx_range", "env.cmd_vy_range")
        )
    except (TypeError, ValueError, IndexError):
        return False  # the ranges' own check names what is wrong with them


def _check_db(c: _Checker) -> None:
    """Db."""
    c.check(
        "db.url",
        _valid_url,
        "a SQLAlchemy URL, e.g. sqlite:///results/lunarexp.db or "
        "postgresql+psycopg://user:pw@host/db",
    )


def _check_runtime(c: _Checker) -> None:
    """Runtime."""
    for key in ("runtime.sim_threads", "runtime.torch_threads"):
        c.check(key, lambda v: isinstance(v, int) and v >= 0, "an integer >= 0 (0 = all cores)")


_SECTIONS = (
    _check_robot,
    _check_contact,
    _check_physics,
    _check_terrain,
    _check_reward,
    _check_curriculum,
    _check_ppo,
    _check_scale,
    _check_eval,
    _check_env,
    _check_db,
    _check_runtime,
)
"""Every config section's checks, in the order their problems are reported."""


def _valid_url(url: Any) -> bool:
    # Here, not at the top: SQLAlchemy (0.2 s) is not needed to import the config package.
    from sqlalchemy.engine import make_url

    make_url(str(url))
    return True
