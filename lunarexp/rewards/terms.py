"""Reward terms: small pure functions over a frozen snapshot of one control step.

A term maps ``(snapshot, **params) -> (N,)`` float64, one value per environment, *before*
its weight. A term's parameters are its keyword-only arguments, with their defaults; the
config sets them as ``reward.params.<term>.<name>``, checked against the signature (and
the term's declared ``checks``) at start-up. Conventions: base frame = the robot base's body
frame (x forward, z up); commands are base-frame (vx, vy, yaw rate). Sign and scale come
only from the weight in ``conf/reward/*.yaml``; ``lunarexp.rewards.RewardManager``
multiplies by the weight, by the control period when ``reward.scale_by_dt``, and by the
curriculum factor for the smoothing group.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepSnapshot:
    """What the reward terms may read about one control step, batched over N envs."""

    cmd: np.ndarray
    """(N, 3) commanded base-frame vx (m/s), vy (m/s), yaw rate (rad/s)."""
    base_linvel_b: np.ndarray
    """(N, 3) base linear velocity in the base frame, m/s."""
    base_angvel_b: np.ndarray
    """(N, 3) base angular velocity in the base frame, rad/s."""
    projected_gravity_b: np.ndarray
    """(N, 3) unit gravity direction in the base frame; (0, 0, -1) when level."""
    q: np.ndarray
    """(N, 12) joint angles, rad."""
    qdot: np.ndarray
    """(N, 12) joint velocities, rad/s."""
    qddot: np.ndarray
    """(N, 12) joint accelerations over the control step (finite difference), rad/s^2."""
    torque_nm: np.ndarray
    """(N, 12) joint torques (actuator forces), Nm."""
    action: np.ndarray
    """(N, 12) policy action this step."""
    last_action: np.ndarray
    """(N, 12) policy action of the previous step."""
    q_min: np.ndarray
    """(12,) lower joint limits, rad."""
    q_max: np.ndarray
    """(12,) upper joint limits, rad."""
    undesired_contacts: np.ndarray
    """(N,) number of non-foot bodies touching the ground."""
    foot_touchdown: np.ndarray
    """(N, 4) bool: the foot made contact during this step and had none the step before."""
    foot_vel_w: np.ndarray
    """(N, 4, 3) foot velocity in the world frame, m/s, at the end of the step before
    touchdown (impact velocity)."""
    foot_air_time_s: np.ndarray
    """(N, 4) time each foot has been off the ground, s, counting this step; at a
    touchdown, the length of the swing that just ended."""
    gait_phase: np.ndarray | None = None
    """(N,) phase of the gait clock in [0, 1) at the end of the step; None without a clock
    (``gait_phase`` term off)."""
    foot_clearance_m: np.ndarray | None = None
    """(N, 4) height of each foot's lowest point above the surface under it (the soil
    surface in soft), m, negative when sunk; None without a gait clock."""
    foot_swing_progress: np.ndarray | None = None
    """(N, 4) how far through its swing the gait clock has each foot, in (0, 1), 0 in
    stance; None without a gait clock."""


TermFn = Callable[..., np.ndarray]

#: Registry of reward terms by name; config weights must name one of these.
TERMS: dict[str, TermFn] = {}
#: Per term, per parameter: (predicate, what it must be), checked at start-up.
PARAM_CHECKS: dict[str, dict[str, tuple[Callable[[float], bool], str]]] = {}


def term(
    name: str, checks: dict[str, tuple[Callable[[float], bool], str]] | None = None
) -> Callable[[TermFn], TermFn]:
    """Register ``fn(snapshot, *, param=default, ...)`` as reward term ``name``."""

    def register(fn: TermFn) -> TermFn:
        if name in TERMS:
            raise ValueError(f"reward term {name!r} registered twice")
        declared = term_params_of(fn)
        if set(checks or {}) - set(declared):
            raise ValueError(f"reward term {name!r}: checks for undeclared params")
        TERMS[name] = fn
        PARAM_CHECKS[name] = dict(checks or {})
        return fn

    return register


def term_params_of(fn: TermFn) -> dict[str, float]:
    """The keyword-only parameters of a term function and their defaults."""
    sig = inspect.signature(fn)
    params = {}
    for p in list(sig.parameters.values())[1:]:
        if p.kind is not inspect.Parameter.KEYWORD_ONLY or p.default is inspect.Parameter.empty:
            raise ValueError(
                f"{fn.__name__}: parameter {p.name!r} must be keyword-only with a default"
            )
        params[p.name] = p.default
    return params


def term_params(reward_cfg, name: str) -> dict[str, object]:
    """The parameters term ``name`` runs with: ``reward.params.<name>`` over the defaults in
    its signature (unchecked; :func:`term_param_problems` checks them)."""
    given = (reward_cfg.get("params") or {}).get(name) or {}
    return {**term_params_of(TERMS[name]), **dict(given)}


def term_param_problems(name: str, params: Mapping[str, object]) -> list[str]:
    """What is wrong with ``reward.params.<name>`` (empty when nothing)."""
    if name not in TERMS:
        return [f"reward.params.{name}: unknown reward term (known: {', '.join(sorted(TERMS))})"]
    declared = term_params_of(TERMS[name])
    problems = []
    for key, value in params.items():
        where = f"reward.params.{name}.{key}"
        if key not in declared:
            takes = ", ".join(declared) or "no parameters"
            problems.append(f"{where}: {name} takes {takes}")
        elif (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            problems.append(f"{where} = {value!r}: must be a finite number")
        elif key in PARAM_CHECKS[name] and not PARAM_CHECKS[name][key][0](float(value)):
            problems.append(f"{where} = {value!r}: must be {PARAM_CHECKS[name][key][1]}")
    return problems


_POSITIVE = (lambda v: v > 0, "> 0")


@term("track_lin_vel", checks={"sigma_sq": _POSITIVE})
def track_lin_vel(s: StepSnapshot, *, sigma_sq: float = 0.25) -> np.ndarray:
    """exp(-|v_cmd,xy - v_xy|^2 / sigma_sq), base frame; sigma_sq in (m/s)^2."""
    err_sq = np.sum((s.cmd[:, :2] - s.base_linvel_b[:, :2]) ** 2, axis=1)
    return np.exp(-err_sq / sigma_sq)


@term("track_yaw_rate", checks={"sigma_sq": _POSITIVE})
def track_yaw_rate(s: StepSnapshot, *, sigma_sq: float = 0.25) -> np.ndarray:
    """exp(-(yaw_rate_cmd - w_z)^2 / sigma_sq); sigma_sq in (rad/s)^2."""
    return np.exp(-((s.cmd[:, 2] - s.base_angvel_b[:, 2]) ** 2) / sigma_sq)


@term("flat_orientation")
def flat_orientation(s: StepSnapshot) -> np.ndarray:
    """|(0, 0, -1) - R^T (0, 0, -1)|^2: zero when level, 4 upside down."""
    level = np.array([0.0, 0.0, -1.0])
    return np.sum((level - s.projected_gravity_b) ** 2, axis=1)


@term("joint_limit_violation")
def joint_limit_violation(s: StepSnapshot) -> np.ndarray:
    """|max(0, q_min - q) + max(0, q - q_max)|^2, rad^2."""
    over = np.maximum(0.0, s.q_min - s.q) + np.maximum(0.0, s.q - s.q_max)
    return np.sum(over**2, axis=1)


@term("undesired_contact")
def undesired_contact(s: StepSnapshot) -> np.ndarray:
    """n_c: number of non-foot bodies in contact with the ground."""
    return s.undesired_contacts.astype(np.float64)


@term("foot_impact_velocity")
def foot_impact_velocity(s: StepSnapshot) -> np.ndarray:
    """sum over feet touching down this step of v_z^2, (m/s)^2."""
    return np.sum(np.where(s.foot_touchdown, s.foot_vel_w[:, :, 2] ** 2, 0.0), axis=1)


@term("joint_torque")
def joint_torque(s: StepSnapshot) -> np.ndarray:
    """|tau|^2, Nm^2."""
    return np.sum(s.torque_nm**2, axis=1)


@term("joint_acceleration")
def joint_acceleration(s: StepSnapshot) -> np.ndarray:
    """|qddot|^2, (rad/s^2)^2."""
    return np.sum(s.qddot**2, axis=1)


@term("action_rate")
def action_rate(s: StepSnapshot) -> np.ndarray:
    """|a_t - a_{t-1}|^2."""
    return np.sum((s.action - s.last_action) ** 2, axis=1)


@term("total_power")
def total_power(s: StepSnapshot) -> np.ndarray:
    """(sum_j max(tau_j qdot_j, 0))^2, W^2: the report's power penalty with no power
    recovery. A braking joint (tau qdot < 0) counts as 0 W rather than cancelling another
    joint's positive work, since the motors do not regenerate."""
    return np.sum(np.maximum(s.torque_nm * s.qdot, 0.0), axis=1) ** 2


@term("lin_vel_progress", checks={"overshoot_slope": (lambda v: v >= 0, ">= 0")})
def lin_vel_progress(s: StepSnapshot, *, overshoot_slope: float = 0.0) -> np.ndarray:
    """Planar velocity along the command direction over the command speed, r, up to 1,
    and 1 - overshoot_slope x (r - 1) above it, clipped to [-1, 1]; 0 for commands slower than
    0.05 m/s. Not in the report: a Gaussian tracking kernel pays a robot that stands still
    under a slow command (docs/conventions.md, "Tracking width"), this term pays nothing
    for standing. With overshoot_slope 0 anything at least as fast as asked gets full
    marks; with 1 the term peaks at the commanded speed and charges overshoot as it
    charges falling short (a tent)."""
    cmd = s.cmd[:, :2]
    speed = np.linalg.norm(cmd, axis=1)
    along = np.sum(s.base_linvel_b[:, :2] * cmd, axis=1) / np.maximum(speed, 1e-9) ** 2
    value = np.where(along > 1.0, 1.0 - overshoot_slope * (along - 1.0), along)
    return np.where(speed > 0.05, np.clip(value, -1.0, 1.0), 0.0)


@term("feet_air_time", checks={"target_s": _POSITIVE})
def feet_air_time(
    s: StepSnapshot, *, target_s: float = 0.25, min_command_m_s: float = 0.05
) -> np.ndarray:
    """sum over feet touching down this step of (swing duration - target_s), s, when the
    planar command is faster than min_command_m_s (else 0). Not in the report: it pays
    steps of at least target_s and charges shuffling (a gait of very short swings)."""
    swing = np.where(s.foot_touchdown, s.foot_air_time_s - target_s, 0.0)
    moving = np.linalg.norm(s.cmd[:, :2], axis=1) > min_command_m_s
    return np.where(moving, swing.sum(axis=1), 0.0)


@term("lin_vel_z")
def lin_vel_z(s: StepSnapshot) -> np.ndarray:
    """v_z^2 of the base, (m/s)^2. Not in the report; quick uses it against hopping."""
    return s.base_linvel_b[:, 2] ** 2


@term("ang_vel_xy")
def ang_vel_xy(s: StepSnapshot) -> np.ndarray:
    """|w_xy|^2 of the base (roll and pitch rates), (rad/s)^2. Not in the report."""
    return np.sum(s.base_angvel_b[:, :2] ** 2, axis=1)


@term(
    "gait_phase",
    checks={
        "frequency_hz": _POSITIVE,
        "swing_height_m": _POSITIVE,
        "sigma_m2": _POSITIVE,
        "duty": (lambda v: 0.0 < v < 1.0, "in (0, 1)"),
        "sunk_swing_weight": (lambda v: v >= 0.0, ">= 0"),
        "hz_per_m_s": (lambda v: v >= 0.0, ">= 0"),
    },
)
def gait_phase(
    s: StepSnapshot,
    *,
    frequency_hz: float = 2.0,
    duty: float = 0.5,
    swing_height_m: float = 0.03,
    sigma_m2: float = 4e-4,
    sunk_swing_weight: float = 0.0,
    hz_per_m_s: float = 0.0,
) -> np.ndarray:
    """exp(-sum_feet (c - h*)^2 / sigma_m2): foot clearances against a trot driven by the
    gait clock (sigma_m2 in m^2): the target h* is 0 in stance and half a sine of peak
    ``swing_height_m`` over the swing. Not in the report. With this term on, the
    environment runs a clock (lunarexp.envs.gait_clock) at ``frequency_hz`` +
    ``hz_per_m_s`` x the commanded planar speed (m/s), each foot in stance for the first
    ``duty`` of its cycle, and shows the policy sin and cos of its phase, so a
    deterministic policy has a rhythm to step to (without one, the quick policies stepped
    only while their exploration noise kicked them and stood still when evaluated without
    it). With ``hz_per_m_s`` 0 every command gets the same cadence, so walking slower
    means shorter strides; a positive value slows the cadence for slow commands, as
    animals do, and keeps the stride nearer one length.

    c is the clearance h (m, negative when sunk) with depth below the surface counted as
    max(h, 0) + w min(h, 0), w = ``sunk_swing_weight`` in swing (target > 0) and 0 in
    stance: sinking into soil in stance is never an error (stance asks for the surface,
    not a depth). With w = 0 a swing foot still in the soil reads as on the surface, so
    on soil, where a foot at rest sinks 2-4 cm, the term gives no signal until the foot
    is out; w = 1 counts the depth, but at the default width a foot that deep is 5-7 cm
    from its target and the term is about exp(-18) there, flat as well (measured:
    docs/ablations.md). On rigid ground h >= 0 up to the contact's penetration (about a
    millimetre), so w changes the term by little there."""
    target = swing_height_m * np.sin(np.pi * s.foot_swing_progress)
    h = s.foot_clearance_m
    c = np.maximum(h, 0.0) + np.where(target > 0.0, sunk_swing_weight * np.minimum(h, 0.0), 0.0)
    err_m2 = np.sum((c - target) ** 2, axis=1)
    return np.exp(-err_m2 / sigma_m2)


@term("swing_foot_depth")
def swing_foot_depth(s: StepSnapshot) -> np.ndarray:
    """Sum over the feet the gait clock has in swing of their depth below the surface, m
    (0 for a foot at or above it). Not in the report; needs the gait clock (the
    ``gait_phase`` term on, checked at start-up), whose swing phases it reads. A linear charge
    (negative weight) for a swing foot left in the soil: ``gait_phase`` reads such a foot
    as on the surface (or, with ``sunk_swing_weight``, saturates at its width), so neither
    tells a foot 3 cm deep from one 1 mm deep, while this pays every millimetre it rises
    until it is out. On rigid ground it only sees the contact's penetration (about a
    millimetre)."""
    in_swing = s.foot_swing_progress > 0.0
    return np.sum(np.where(in_swing, np.maximum(-s.foot_clearance_m, 0.0), 0.0), axis=1)


#: Terms that read the gait clock's snapshot fields and so need ``gait_phase`` on.
CLOCK_TERMS = ("gait_phase", "swing_foot_depth")


def gait_clock_hz(reward_cfg) -> float:
    """Frequency of the gait clock under a standing command, Hz:
    ``reward.params.gait_phase.frequency_hz`` (or the term's default) when the
    ``gait_phase`` term has a nonzero weight, else 0 (no clock)."""
    return gait_clock_params(reward_cfg)[0]


def gait_clock_params(reward_cfg) -> tuple[float, float, float]:
    """(frequency under a standing command, Hz; increase per m/s of commanded planar
    speed, Hz s/m; duty factor) of the gait clock, from ``reward.params.gait_phase``;
    frequencies (0, 0) when the ``gait_phase`` term is off."""
    params = term_params(reward_cfg, "gait_phase")
    if float((reward_cfg.get("weights") or {}).get("gait_phase", 0.0)) == 0.0:
        return 0.0, 0.0, float(params["duty"])
    return float(params["frequency_hz"]), float(params["hz_per_m_s"]), float(params["duty"])
