"""Joint power and motor loss model of the report (Maxon DT50M drives).

Conventions
-----------
- ``torque_nm`` is the joint-side (output) torque in N m and ``qdot_rad_s`` the joint
  velocity in rad/s, exactly what the simulator reports per joint.
- Every term returned by :func:`motor_power` is **per joint** (one motor, one gearbox,
  one driver per joint), in W, with the broadcast shape of the inputs. A robot figure is
  the sum over its 12 joints: :func:`robot_power` does that sum.
- The motor current is ``i = tau / (eta_gear N k_tau)``: the gearbox multiplies motor
  torque by ``N`` and passes a fraction ``eta_gear`` of it.
- No regeneration: ``P_mech = max(tau qdot, 0)``. While a joint is braked by its load
  (negative power) the mechanical, gear and motor terms are 0, but the winding term
  (the motor still carries current to make the torque) and the driver's constant
  electronics draw remain.

Report equations (section on the power loss model)::

    P_mech    = max(tau qdot, 0)
    P_motor   = (1 - eta_motor) P_mech
    P_gear    = (1 - eta_gear) P_mech
    P_driver  = alpha / (eta_gear N k_tau)^2 tau^2 + beta / (eta_gear k_tau) P_mech + P_elec
    P_winding = 3 R_s / (eta_gear N k_tau)^2 tau^2
    P_loss    = P_gear + P_motor + P_winding + P_driver
    P_total   = P_mech + P_loss

Gear and motor losses are written, as in the report, as fractions of the output power
(not as ``P_mech / eta - P_mech``); the ``beta`` term is kept in the report's form even
though ``beta / (eta_gear k_tau)`` is not dimensionless; both ``alpha`` and ``beta`` are
0 for the DT50M, so neither choice changes a number.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

POWER_TERMS = ("mech", "gear", "motor", "winding", "driver", "loss", "total")
"""Keys of the dict returned by :func:`motor_power`."""


@dataclass(frozen=True)
class MotorParams:
    """Loss-model parameters of one joint drive (motor + gearbox + driver)."""

    eta_gear: float
    """Gearbox efficiency, in (0, 1]."""
    eta_motor: float
    """Motor efficiency, in (0, 1]: fraction of the mechanical power lost is 1 - eta_motor."""
    r_s_ohm: float
    """Winding resistance per phase, ohm (3 phases)."""
    gear_ratio: float
    """Gear reduction N (motor turns per joint turn)."""
    k_tau_nm_per_a: float
    """Motor torque constant, N m per A, motor side."""
    alpha: float
    """Driver loss coefficient on the squared current (report's generic coefficient)."""
    beta: float
    """Driver loss coefficient on the mechanical power (report's generic coefficient)."""
    p_elec_w: float
    """Constant electronics draw of this joint's driver, W per motor."""

    def __post_init__(self) -> None:
        if not (0.0 < self.eta_gear <= 1.0 and 0.0 < self.eta_motor <= 1.0):
            raise ValueError(f"efficiencies must lie in (0, 1]: {self}")
        if self.r_s_ohm < 0 or self.gear_ratio <= 0 or self.k_tau_nm_per_a <= 0:
            raise ValueError(f"need r_s_ohm >= 0, gear_ratio > 0, k_tau_nm_per_a > 0: {self}")
        if self.alpha < 0 or self.beta < 0 or self.p_elec_w < 0:
            raise ValueError(f"loss coefficients must be non-negative: {self}")

    @property
    def current_per_torque_a_per_nm(self) -> float:
        """Motor current per joint torque, 1 / (eta_gear N k_tau), A per N m."""
        return 1.0 / (self.eta_gear * self.gear_ratio * self.k_tau_nm_per_a)


DT50M = MotorParams(
    eta_gear=0.95,
    eta_motor=0.92,
    r_s_ohm=0.748,
    gear_ratio=18,
    k_tau_nm_per_a=0.105,
    alpha=0.0,
    beta=0.0,
    p_elec_w=0.748,
)
"""Maxon DT50M as tabulated in the report (motor model table).

``p_elec_w`` is counted once **per motor**: each joint has its own driver, and a driver
draws its electronics power whether or not the joint moves, so a 12-joint robot pays
12 x 0.748 = 8.98 W just to keep its drives powered.

The report's result tables use the same per-joint/per-robot split (docs/conventions.md,
"Power-table semantics": "Power Loss" is per joint, "Mechanical"/"Total Power" per robot,
2.27 + 12 x 0.474 = 7.96 W) but they cannot contain this constant draw: every loss term is
non-negative, so a per-joint mean loss is at least P_elec = 0.748 W > 0.474 W. The tables
are reproduced by :data:`DT50M_AS_TABULATED` (P_elec = 0); see its docstring for the check.
"""

DT50M_AS_TABULATED = replace(DT50M, p_elec_w=0.0)
"""DT50M without the driver's constant draw: the model the report's tables match.

Check from the tables' own moments (pooled over joints and time, E[tau^2] = mu^2 +
sigma^2 of |tau|): mean per-joint loss = 3 R_s/(eta_gear N k_tau)^2 E[tau^2] +
(2 - eta_gear - eta_motor) P_mech_robot / 12. Slow rigid: 0.6961 x (0.418^2 + 0.685^2) +
0.13 x 2.27 / 12 = 0.473 W against the tabulated 0.474 W; the other three columns agree
to 0.002 W as well, and adding 0.748 W would give 1.22 W. Use it only to compare with the
report; :data:`DT50M` is the physical model.
"""


def motor_power(
    torque_nm: np.ndarray, qdot_rad_s: np.ndarray, motor: MotorParams = DT50M
) -> dict[str, np.ndarray]:
    """Per-joint power terms of the report's loss model, W.

    Args:
        torque_nm: joint-side torque, N m, any shape.
        qdot_rad_s: joint velocity, rad/s, broadcastable against ``torque_nm``.
        motor: drive parameters, the same for every joint.

    Returns:
        Dict keyed by :data:`POWER_TERMS` ("mech", "gear", "motor", "winding", "driver",
        "loss", "total"), each a float array of the broadcast shape, W **per joint**
        (``driver`` and therefore ``loss``/``total`` include ``motor.p_elec_w`` once per
        element). Sum over the joint axis (:func:`robot_power`) for a robot figure.

    Raises:
        ValueError: if the shapes of ``torque_nm`` and ``qdot_rad_s`` do not broadcast.
    """
    tau = np.asarray(torque_nm, dtype=float)
    qdot = np.asarray(qdot_rad_s, dtype=float)
    try:
        shape = np.broadcast_shapes(tau.shape, qdot.shape)
    except ValueError as err:
        raise ValueError(
            f"torque_nm shape {tau.shape} and qdot_rad_s shape {qdot.shape} do not broadcast"
        ) from err
    tau = np.broadcast_to(tau, shape)
    qdot = np.broadcast_to(qdot, shape)
    return motor_power_from_means(np.maximum(tau * qdot, 0.0), tau * tau, motor=motor)


def motor_power_from_means(
    power_mech_w: np.ndarray, torque_sq_nm2: np.ndarray, motor: MotorParams = DT50M
) -> dict[str, np.ndarray]:
    """Per-joint power terms from the loss model's two inputs, W.

    Every term is linear in ``P_mech = max(tau qdot, 0)`` and in ``tau^2``, so evaluated
    on their means over an interval it gives the mean of each term over that interval
    (the physics-rate reading of :class:`JointIntervalMeans`).

    Args:
        power_mech_w: mechanical power max(tau qdot, 0) per joint (or its mean), W.
        torque_sq_nm2: squared joint torque (or its mean), (N m)^2, same shape.
        motor: drive parameters, the same for every joint.

    Returns:
        As :func:`motor_power`.
    """
    mech = np.asarray(power_mech_w, dtype=float)
    current_sq = np.asarray(torque_sq_nm2, dtype=float) * motor.current_per_torque_a_per_nm**2
    gear = (1.0 - motor.eta_gear) * mech
    motor_loss = (1.0 - motor.eta_motor) * mech
    winding = 3.0 * motor.r_s_ohm * current_sq
    driver = (
        motor.alpha * current_sq
        + motor.beta / (motor.eta_gear * motor.k_tau_nm_per_a) * mech
        + motor.p_elec_w
    )
    loss = gear + motor_loss + winding + driver
    return {
        "mech": mech,
        "gear": gear,
        "motor": motor_loss,
        "winding": winding,
        "driver": driver,
        "loss": loss,
        "total": mech + loss,
    }


def robot_power(terms: dict[str, np.ndarray], joint_axis: int = -1) -> dict[str, np.ndarray]:
    """Sum per-joint power terms over the joint axis: W **per robot**.

    Args:
        terms: dict from :func:`motor_power` with arrays of shape (..., J).
        joint_axis: axis holding the joints.

    Returns:
        Same keys, each summed over ``joint_axis``; the constant driver draw is counted
        J times.
    """
    return {name: np.sum(value, axis=joint_axis) for name, value in terms.items()}


JOINT_MEAN_COLUMNS = (
    "power_mech_w",
    "power_net_w",
    "torque_abs_mean_nm",
    "torque_sq_mean_nm2",
    "torque_abs_max_nm",
)
"""Keys of :meth:`JointIntervalMeans.means`, named as the ``joint_samples`` columns."""


class JointIntervalMeans:
    """Running means over one interval (a control step) of each joint's torque and power.

    :meth:`add` takes one reading per physics substep: the torque applied during the
    substep (MuJoCo's ``actuator_force`` after ``mj_step``, computed at the substep's
    start) and the joint velocity after it, the one that advances the joint angle over
    the substep (semi-implicit Euler), so ``mean(tau qdot) x interval`` is the work
    ``sum tau dq`` the joint did. Arrays of any fixed shape, e.g. (N envs, 12 joints).
    """

    def __init__(self, shape: tuple[int, ...]):
        self._mech = np.zeros(shape)
        self._net = np.zeros(shape)
        self._abs = np.zeros(shape)
        self._sq = np.zeros(shape)
        self._max = np.zeros(shape)
        self._count = 0

    def reset(self) -> None:
        """Start a new interval."""
        for buf in (self._mech, self._net, self._abs, self._sq, self._max):
            buf.fill(0.0)
        self._count = 0

    def add(self, torque_nm: np.ndarray, qdot_rad_s: np.ndarray) -> None:
        """One reading: joint torque, N m, and joint velocity, rad/s."""
        net = torque_nm * qdot_rad_s
        self._net += net
        self._mech += np.maximum(net, 0.0)
        magnitude = np.abs(torque_nm)
        self._abs += magnitude
        self._sq += magnitude * magnitude
        np.maximum(self._max, magnitude, out=self._max)
        self._count += 1

    def add_series(self, torque_nm: np.ndarray, qdot_rad_s: np.ndarray) -> None:
        """Several readings at once, the substeps along axis 1: arrays of shape
        (shape[0], K, *shape[1:]), e.g. (N envs, K substeps, 12 joints). The same as K
        calls of :meth:`add` in substep order (bit for bit on a fresh interval: each sum
        runs over the substeps in order)."""
        net = torque_nm * qdot_rad_s
        self._net += net.sum(axis=1)
        self._mech += np.maximum(net, 0.0).sum(axis=1)
        magnitude = np.abs(torque_nm)
        self._abs += magnitude.sum(axis=1)
        self._sq += (magnitude * magnitude).sum(axis=1)
        np.maximum(self._max, magnitude.max(axis=1), out=self._max)
        self._count += torque_nm.shape[1]

    def means(self) -> dict[str, np.ndarray]:
        """New arrays keyed by :data:`JOINT_MEAN_COLUMNS`: means of max(tau qdot, 0) and
        tau qdot (W), of |tau| (N m) and tau^2 ((N m)^2), and the peak |tau| (N m)."""
        if self._count == 0:
            raise ValueError("no reading added since the last reset")
        k = float(self._count)
        return {
            "power_mech_w": self._mech / k,
            "power_net_w": self._net / k,
            "torque_abs_mean_nm": self._abs / k,
            "torque_sq_mean_nm2": self._sq / k,
            "torque_abs_max_nm": self._max.copy(),
        }
