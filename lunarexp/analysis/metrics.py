"""Per-traversal locomotion metrics from recorded arrays (pure, batched numpy).

Conventions
-----------
- Arrays are time-major with optional leading batch axes: ``(..., T, ...)``; one
  rollout has no leading axis, a batch of B rollouts of equal length has ``(B, T, ...)``.
  Every metric reduces the time (and joint) axes and keeps the leading ones.
- Samples are taken once per control step, ``dt_s`` apart (50 Hz: 0.02 s). Energies
  use the rectangle rule ``E = sum_t P_t dt``: each sample stands for the control step
  that follows it, which matches a zero-order-hold controller and integrates a constant
  exactly and a sinusoid over whole periods exactly. Evaluation passes each step's power
  as its mean over the step's physics substeps (``eval.power_sampling = physics``), so the
  rule then integrates the physics-rate power exactly, whatever the gait's frequency.
- Positions are world frame, metres, z up; only x and y are used. The distance of a
  traversal is the length of its low-passed base path (:func:`distance_m`): the body sways
  sideways and back and forth at the gait frequency, and the raw polyline
  (:func:`path_length_m`) counts that sway as distance. Velocities in
  :func:`tracking_error` may be in any frame as long as command and measurement share it
  (the report's commands are in the base's yaw-aligned frame).
- Power inputs are **per joint** ``(..., T, J)``, W (see :mod:`lunarexp.analysis.power`);
  energies are **per robot** (summed over joints), J.
"""

from __future__ import annotations

import numpy as np

MIN_COMMAND_SPEED_M_S = 1e-3
"""Commands slower than this are treated as "stand still" and left out of the
relative tracking error (whose denominator is the commanded speed)."""

DISTANCE_WINDOW_S = 1.0
"""Width of the moving average that low-passes the base path for :func:`distance_m`, s.

Sway of amplitude A at frequency f adds about (2 pi f A)^2 / (4 v^2) to the length of a
path walked at speed v (1 cm at 1.5 Hz, 0.2 m/s: +5.5 %). A centred moving average of
width W scales the sway by |sinc(f W)| = |sin(pi f W) / (pi f W)|, so what is left,
(2 pi f A sinc(f W))^2 / (4 v^2) <= A^2 / (v W)^2, is bounded whatever the gait frequency:
with W = 1 s, 1 cm of sway at 0.2 m/s adds at most 0.25 %. The path itself curves slowly
(yaw rate <= 0.05 rad/s: radius >= 4 m) and a 1 s average shortens it by well under 0.1 %."""


def path_length_m(base_xy: np.ndarray) -> np.ndarray:
    """Length of the horizontal base path, m.

    Args:
        base_xy: (..., T, 2) base position in the world frame, m.

    Returns:
        (...) sum of the T - 1 straight segments between successive samples (a polygon
        through the samples: it slightly underestimates a curved path).
    """
    xy = _as_float(base_xy, "base_xy", min_ndim=2)
    if xy.shape[-1] != 2:
        raise ValueError(f"base_xy must end in 2 (x, y), got shape {xy.shape}")
    return np.linalg.norm(np.diff(xy, axis=-2), axis=-1).sum(axis=-1)


def low_passed_path(
    base_xy: np.ndarray, dt_s: float, window_s: float = DISTANCE_WINDOW_S
) -> np.ndarray:
    """Centred moving average of the base path over ``window_s``, with its end points kept.

    The window spans the odd number of samples nearest ``window_s / dt_s`` (at least 1).
    Near the ends the path is extended by its point reflection through the end point
    (x[-k] = 2 x[0] - x[k]), so the average keeps the start and end points exactly and a
    path walked straight at constant speed is left unchanged.

    Args:
        base_xy: (..., T, 2) base position, world frame, m.
        dt_s: sample period, s.
        window_s: averaging width, s (0: the path as it is).

    Returns:
        (..., T, 2) low-passed path, m.
    """
    xy = _as_float(base_xy, "base_xy", min_ndim=2)
    _check_dt(dt_s)
    if not window_s >= 0:
        raise ValueError(f"window_s must be >= 0, got {window_s}")
    n_t = xy.shape[-2]
    half = min(int(round(window_s / dt_s / 2)), n_t - 1)
    if half <= 0:
        return xy.copy()
    start, end = xy[..., :1, :], xy[..., -1:, :]
    head = 2 * start - xy[..., half:0:-1, :]
    tail = 2 * end - xy[..., -2 : -half - 2 : -1, :]
    padded = np.concatenate([head, xy, tail], axis=-2)
    cumsum = np.cumsum(padded, axis=-2)
    cumsum = np.concatenate([np.zeros_like(cumsum[..., :1, :]), cumsum], axis=-2)
    width = 2 * half + 1
    return (cumsum[..., width:, :] - cumsum[..., :-width, :]) / width


def distance_m(base_xy: np.ndarray, dt_s: float, window_s: float = DISTANCE_WINDOW_S) -> np.ndarray:
    """Distance travelled, m: length of the low-passed base path (:func:`low_passed_path`).

    This, not the raw :func:`path_length_m`, is the distance of MCOT and of the net
    tracking error: sway at the gait frequency does not move the robot anywhere.

    Args:
        base_xy: (..., T, 2) base position, world frame, m.
        dt_s: sample period, s.
        window_s: averaging width, s (:data:`DISTANCE_WINDOW_S`).

    Returns:
        (...) distance, m.
    """
    return path_length_m(low_passed_path(base_xy, dt_s, window_s))


def mech_energy_j(power_mech_w: np.ndarray, dt_s: float) -> np.ndarray:
    """Mechanical energy of the robot, J: sum over joints and time of P_mech dt.

    Args:
        power_mech_w: (..., T, J) per-joint mechanical power, W (``motor_power()["mech"]``).
        dt_s: sample period, s.

    Returns:
        (...) energy per robot, rectangle rule (module docstring).
    """
    return _energy_j(power_mech_w, dt_s, "power_mech_w")


def total_energy_j(power_total_w: np.ndarray, dt_s: float) -> np.ndarray:
    """Total electrical energy of the robot, J: sum over joints and time of P_total dt.

    Args:
        power_total_w: (..., T, J) per-joint total power, W (``motor_power()["total"]``).
        dt_s: sample period, s.

    Returns:
        (...) energy per robot, rectangle rule (module docstring).
    """
    return _energy_j(power_total_w, dt_s, "power_total_w")


def mcot(
    mech_energy_j: np.ndarray, mass_kg: float, gravity_m_s2: float, distance_m: np.ndarray
) -> np.ndarray:
    """Mechanical cost of transport, dimensionless: E_mech / (m g d).

    Args:
        mech_energy_j: (...) mechanical energy, J.
        mass_kg: robot mass, kg (13.5 for the report's robot).
        gravity_m_s2: gravity, m/s^2 (1.62 on the Moon).
        distance_m: (...) distance travelled, m.

    Returns:
        (...) MCOT; NaN where the distance is 0 (undefined for a robot that did not move).
    """
    if mass_kg <= 0 or gravity_m_s2 <= 0:
        raise ValueError(f"mass_kg and gravity_m_s2 must be positive: {mass_kg}, {gravity_m_s2}")
    energy = np.asarray(mech_energy_j, dtype=float)
    distance = np.asarray(distance_m, dtype=float)
    if np.any(distance < 0):
        raise ValueError("distance_m must be non-negative")
    weight_distance = mass_kg * gravity_m_s2 * distance
    safe = np.where(weight_distance > 0, weight_distance, 1.0)
    return np.where(weight_distance > 0, energy / safe, np.nan)


def tracking_error(cmd_vxy_base: np.ndarray, v_xy_base: np.ndarray) -> np.ndarray:
    """Mean relative velocity tracking error, dimensionless.

    ``mean_t ||v_cmd(t) - v(t)|| / ||v_cmd(t)||`` over the samples whose commanded speed
    is at least :data:`MIN_COMMAND_SPEED_M_S`; 0 is perfect tracking, 1 is standing still
    under a command.

    Args:
        cmd_vxy_base: (..., T, 2) commanded planar velocity, m/s.
        v_xy_base: (..., T, 2) measured planar velocity in the same frame, m/s.

    Returns:
        (...) error; NaN where no sample carries a command.
    """
    cmd = _as_float(cmd_vxy_base, "cmd_vxy_base", min_ndim=2)
    vel = _as_float(v_xy_base, "v_xy_base", min_ndim=2)
    if cmd.shape != vel.shape or cmd.shape[-1] != 2:
        raise ValueError(f"need equal (..., T, 2) shapes, got {cmd.shape} and {vel.shape}")
    cmd_speed = np.linalg.norm(cmd, axis=-1)
    moving = cmd_speed >= MIN_COMMAND_SPEED_M_S
    rel = np.linalg.norm(cmd - vel, axis=-1) / np.where(moving, cmd_speed, 1.0)
    count = moving.sum(axis=-1)
    total = np.where(moving, rel, 0.0).sum(axis=-1)
    return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def net_tracking_error(distance_m: np.ndarray, commanded_distance_m: np.ndarray) -> np.ndarray:
    """Relative error of the distance covered, |d - d_cmd| / d_cmd, dimensionless.

    The report's "net tracking error of 5 % over a 10 m traversal".
    """
    distance = np.asarray(distance_m, dtype=float)
    commanded = np.asarray(commanded_distance_m, dtype=float)
    if np.any(commanded <= 0):
        raise ValueError("commanded_distance_m must be positive")
    return np.abs(distance - commanded) / commanded


def commanded_distance_m(cmd_vxy_base: np.ndarray, dt_s: float) -> np.ndarray:
    """Length of the commanded path, m: sum_t ||v_cmd(t)|| dt (rectangle rule).

    Speed is frame-independent, so this holds for commands in a rotating base frame too
    (0.2 m/s for 50 s -> 10 m).
    """
    cmd = _as_float(cmd_vxy_base, "cmd_vxy_base", min_ndim=2)
    _check_dt(dt_s)
    return np.linalg.norm(cmd, axis=-1).sum(axis=-1) * dt_s


def traversal_metrics(
    base_xy: np.ndarray,
    power_mech_w: np.ndarray,
    power_total_w: np.ndarray,
    cmd_vxy_base: np.ndarray,
    v_xy_base: np.ndarray,
    dt_s: float,
    mass_kg: float = 13.5,
    gravity_m_s2: float = 1.62,
    commanded_distance: np.ndarray | float | None = None,
    distance_window_s: float = DISTANCE_WINDOW_S,
) -> dict[str, np.ndarray]:
    """All per-traversal metrics of one rollout (or a batch along a leading axis).

    Args:
        base_xy: (..., T, 2) base position, world frame, m.
        power_mech_w: (..., T, J) per-joint mechanical power, W.
        power_total_w: (..., T, J) per-joint total power, W.
        cmd_vxy_base: (..., T, 2) commanded planar velocity, m/s.
        v_xy_base: (..., T, 2) measured planar velocity, same frame, m/s.
        dt_s: sample period, s.
        mass_kg: robot mass, kg.
        gravity_m_s2: gravity, m/s^2.
        commanded_distance: distance the traversal asks for, m; default the length of the
            commanded path (:func:`commanded_distance_m`).
        distance_window_s: low-pass width of :func:`distance_m`, s.

    Returns:
        Dict with ``distance_m`` (low-passed path length, :func:`distance_m`),
        ``path_length_m`` (raw polyline), ``mech_energy_j`` and ``total_energy_j`` (per
        robot), ``mcot``, ``tracking_error``, ``net_tracking_error``; each an array of the
        leading shape (0-d for one rollout).
    """
    arrays = {
        "base_xy": base_xy,
        "power_mech_w": power_mech_w,
        "power_total_w": power_total_w,
        "cmd_vxy_base": cmd_vxy_base,
        "v_xy_base": v_xy_base,
    }
    lengths = {_as_float(a, name, min_ndim=2).shape[-2] for name, a in arrays.items()}
    if len(lengths) != 1:
        raise ValueError(f"inputs disagree on the number of samples T: {sorted(lengths)}")
    distance = distance_m(base_xy, dt_s, distance_window_s)
    e_mech = mech_energy_j(power_mech_w, dt_s)
    e_total = total_energy_j(power_total_w, dt_s)
    if commanded_distance is None:
        commanded_distance = commanded_distance_m(cmd_vxy_base, dt_s)
    lead_shapes = {distance.shape, e_mech.shape, e_total.shape}
    if len(lead_shapes) != 1:
        raise ValueError(f"inputs disagree on the batch shape: {lead_shapes}")
    return {
        "distance_m": distance,
        "path_length_m": path_length_m(base_xy),
        "mech_energy_j": e_mech,
        "total_energy_j": e_total,
        "mcot": mcot(e_mech, mass_kg, gravity_m_s2, distance),
        "tracking_error": tracking_error(cmd_vxy_base, v_xy_base),
        "net_tracking_error": net_tracking_error(distance, commanded_distance),
    }


def _energy_j(power_w: np.ndarray, dt_s: float, name: str) -> np.ndarray:
    power = _as_float(power_w, name, min_ndim=2)
    _check_dt(dt_s)
    return power.sum(axis=(-2, -1)) * dt_s


def _check_dt(dt_s: float) -> None:
    if not dt_s > 0:
        raise ValueError(f"dt_s must be positive, got {dt_s}")


def _as_float(x: np.ndarray, name: str, min_ndim: int) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim < min_ndim:
        raise ValueError(f"{name} needs at least {min_ndim} axes (..., T, ...), got {arr.shape}")
    return arr
