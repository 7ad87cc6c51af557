"""Report loss model (power.py): values derived by hand from the report's equations."""

import dataclasses

import numpy as np
import pytest

from lunarexp.analysis.power import (
    DT50M,
    DT50M_AS_TABULATED,
    JOINT_MEAN_COLUMNS,
    POWER_TERMS,
    JointIntervalMeans,
    MotorParams,
    motor_power,
    motor_power_from_means,
    robot_power,
)

# Motor current per joint torque of the DT50M: 1 / (eta_gear N k_tau) = 1 / (0.95 x 18 x 0.105).
I_PER_TAU = 1.0 / (0.95 * 18 * 0.105)
# Winding loss per squared joint torque:
# 3 R_s i^2 / tau^2 = 3 x 0.748 x I_PER_TAU^2 ~ 0.696 W/(N m)^2.
WINDING_PER_TAU_SQ = 3 * 0.748 * I_PER_TAU**2


def test_dt50m_matches_report_motor_table():
    assert DT50M == MotorParams(
        eta_gear=0.95,
        eta_motor=0.92,
        r_s_ohm=0.748,
        gear_ratio=18,
        k_tau_nm_per_a=0.105,
        alpha=0.0,
        beta=0.0,
        p_elec_w=0.748,
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        DT50M.p_elec_w = 0.0


def test_positive_power_point_by_hand():
    # tau = 2 N m, qdot = 1.5 rad/s: P_mech = 3 W; gear 5 % and motor 8 % of it.
    p = motor_power(2.0, 1.5)
    assert set(p) == set(POWER_TERMS)
    winding = 3 * 0.748 / (0.95 * 18 * 0.105) ** 2 * 2.0**2  # ~2.784 W
    assert p["mech"] == pytest.approx(3.0)
    assert p["gear"] == pytest.approx(0.05 * 3.0)
    assert p["motor"] == pytest.approx(0.08 * 3.0)
    assert p["winding"] == pytest.approx(winding)
    assert p["driver"] == pytest.approx(0.748)  # alpha = beta = 0: only P_elec
    assert p["loss"] == pytest.approx(0.15 + 0.24 + winding + 0.748)
    assert p["total"] == pytest.approx(3.0 + 0.15 + 0.24 + winding + 0.748)


def test_negative_power_keeps_winding_and_electronics():
    # Braking: tau qdot = -3 W is not recovered; the current still heats the winding.
    p = motor_power(2.0, -1.5)
    assert p["mech"] == 0.0 and p["gear"] == 0.0 and p["motor"] == 0.0
    assert p["winding"] == pytest.approx(WINDING_PER_TAU_SQ * 4.0)
    assert p["loss"] == pytest.approx(WINDING_PER_TAU_SQ * 4.0 + 0.748)
    assert p["total"] == pytest.approx(p["loss"])


def test_idle_joint_draws_only_electronics():
    p = motor_power(np.zeros(12), np.zeros(12))
    np.testing.assert_allclose(p["total"], np.full(12, 0.748))
    # Per robot: one driver per joint -> 12 x 0.748 W.
    assert robot_power(p)["total"] == pytest.approx(12 * 0.748)


def test_driver_coefficients_follow_report_form():
    # alpha on i^2 and beta on P_mech / (eta_gear k_tau), values picked to check each factor.
    motor = dataclasses.replace(DT50M, alpha=0.5, beta=0.01, p_elec_w=0.0)
    p = motor_power(3.0, 1.0, motor)
    expected = 0.5 * (3.0 * I_PER_TAU) ** 2 + 0.01 / (0.95 * 0.105) * 3.0
    assert p["driver"] == pytest.approx(expected)


def test_broadcasts_over_time_and_joints():
    tau = np.ones((5, 12))
    qdot = np.linspace(-1, 1, 12)  # broadcast along time
    p = motor_power(tau, qdot)
    for value in p.values():
        assert value.shape == (5, 12)
    np.testing.assert_allclose(p["mech"][0], np.maximum(qdot, 0))


def test_shape_mismatch_raises():
    with pytest.raises(ValueError, match="broadcast"):
        motor_power(np.ones((5, 12)), np.ones((5, 4)))


@pytest.mark.parametrize(
    "bad", [dict(eta_gear=0.0), dict(eta_motor=1.2), dict(gear_ratio=0), dict(p_elec_w=-1)]
)
def test_invalid_motor_params_raise(bad):
    with pytest.raises(ValueError):
        dataclasses.replace(DT50M, **bad)


def test_report_table_per_joint_loss_and_per_robot_total():
    # docs/conventions.md, "Power-table semantics": robot mechanical 2.27 W + 12 joints
    # x 0.474 W per-joint loss = 7.96 W.
    # Build 12 joints each with P_mech = 2.27/12 W whose loss is 0.474 W, pick tau to match.
    motor = DT50M_AS_TABULATED
    mech_joint = 2.27 / 12
    winding_needed = 0.474 - 0.13 * mech_joint
    tau = np.sqrt(winding_needed / WINDING_PER_TAU_SQ)
    p = motor_power(np.full(12, tau), np.full(12, mech_joint / tau), motor)
    np.testing.assert_allclose(p["loss"], 0.474)
    robot = robot_power(p)
    assert robot["mech"] == pytest.approx(2.27)
    assert robot["total"] == pytest.approx(7.96, abs=0.005)


@pytest.mark.parametrize(
    "abs_tau_mean, abs_tau_std, mech_robot_w, loss_joint_w",
    [  # report traversal tables: slow rigid, slow soft, fast rigid, fast soft
        (0.418, 0.685, 2.27, 0.474),
        (0.521, 0.688, 2.01, 0.542),
        (0.519, 0.743, 3.59, 0.613),
        (0.591, 0.734, 3.03, 0.653),
    ],
)
def test_report_tables_match_loss_model_without_p_elec(
    abs_tau_mean, abs_tau_std, mech_robot_w, loss_joint_w
):
    # The mean loss is linear in P_mech and in tau^2, so the tables' pooled moments fix it:
    # E[loss] = c_w E[tau^2] + (1 - 0.95 + 1 - 0.92) E[P_mech] (+ P_elec),
    # E[tau^2] = mu^2 + sigma^2.
    # A two-sample trace tau = mu -+ sigma has that second moment; qdot is set per sample so
    # both samples deliver the table's per-joint mechanical power P_mech_robot / 12.
    tau = np.array([abs_tau_mean - abs_tau_std, abs_tau_mean + abs_tau_std])
    qdot = (mech_robot_w / 12) / tau
    tabulated = motor_power(tau, qdot, DT50M_AS_TABULATED)
    np.testing.assert_allclose(tabulated["mech"], mech_robot_w / 12)
    expected = WINDING_PER_TAU_SQ * (abs_tau_mean**2 + abs_tau_std**2) + 0.13 * mech_robot_w / 12
    assert tabulated["loss"].mean() == pytest.approx(expected)
    # Only the model without the per-motor constant draw reproduces the table (to rounding).
    assert tabulated["loss"].mean() == pytest.approx(loss_joint_w, abs=0.005)
    physical = motor_power(tau, qdot, DT50M)
    assert physical["loss"].mean() == pytest.approx(expected + 0.748)


def test_loss_model_on_interval_means_is_the_mean_loss():
    # Every term is linear in P_mech and tau^2, so the model on the means of a series
    # equals the mean of the model over it (here a braking and a driving sample).
    tau, qdot = np.array([2.0, -1.0, 3.0]), np.array([1.5, 2.0, 0.5])
    per_sample = motor_power(tau, qdot)
    on_means = motor_power_from_means(np.maximum(tau * qdot, 0.0).mean(), (tau**2).mean())
    for term in POWER_TERMS:
        assert on_means[term] == pytest.approx(per_sample[term].mean()), term


def test_interval_means_of_an_alternating_torque_by_hand():
    # Substeps: tau = 1, -3, 1, -3 N m at qdot = 2 rad/s: tau qdot = 2, -6, 2, -6 W.
    acc = JointIntervalMeans((1,))
    for tau in (1.0, -3.0, 1.0, -3.0):
        acc.add(np.array([tau]), np.array([2.0]))
    means = acc.means()
    assert set(means) == set(JOINT_MEAN_COLUMNS)
    assert means["power_mech_w"][0] == pytest.approx(1.0)  # (2 + 0 + 2 + 0) / 4
    assert means["power_net_w"][0] == pytest.approx(-2.0)  # (2 - 6 + 2 - 6) / 4
    assert means["torque_abs_mean_nm"][0] == pytest.approx(2.0)
    assert means["torque_sq_mean_nm2"][0] == pytest.approx(5.0)  # (1 + 9) / 2
    assert means["torque_abs_max_nm"][0] == pytest.approx(3.0)
    acc.reset()
    acc.add(np.array([0.5]), np.array([-1.0]))
    assert acc.means()["torque_abs_max_nm"][0] == pytest.approx(0.5)  # a new interval
    # The same four substeps handed over at once (substeps along axis 1) give the same.
    series = JointIntervalMeans((1,))
    series.add_series(np.array([[1.0, -3.0, 1.0, -3.0]]), np.full((1, 4), 2.0))
    for key, value in series.means().items():
        assert value[0] == means[key][0], key
