"""Traversal metrics (metrics.py) on synthetic traces with answers derived by hand."""

import numpy as np
import pytest

from lunarexp.analysis.metrics import (
    commanded_distance_m,
    distance_m,
    low_passed_path,
    mcot,
    mech_energy_j,
    net_tracking_error,
    path_length_m,
    total_energy_j,
    tracking_error,
    traversal_metrics,
)

DT = 0.02  # 50 Hz control


def test_straight_path_length():
    # 0.2 m/s along a 3-4-5 direction for 50 s: 10 m whatever the sampling.
    t = np.arange(2501) * DT
    xy = np.stack([0.6 * 0.2 * t, 0.8 * 0.2 * t], axis=-1) + [1.0, -2.0]
    assert path_length_m(xy) == pytest.approx(10.0)


def test_circle_path_length_is_inscribed_polygon_perimeter():
    # n samples around a closed circle of radius r: n chords of 2 r sin(pi/n).
    r, n = 1.5, 40
    theta = np.linspace(0, 2 * np.pi, n + 1)
    xy = r * np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    assert path_length_m(xy) == pytest.approx(n * 2 * r * np.sin(np.pi / n))
    assert path_length_m(xy) == pytest.approx(2 * np.pi * r, rel=2e-3)  # (pi/n)^2/6 ~ 1e-3


def test_path_length_batches_over_leading_axis():
    xy = np.zeros((3, 5, 2))
    xy[1, :, 0] = np.arange(5)  # 4 m
    xy[2, :, 1] = -2 * np.arange(5)  # 8 m
    np.testing.assert_allclose(path_length_m(xy), [0.0, 4.0, 8.0])


def _swaying_walk(speed_m_s=0.2, duration_s=50.0, sway_m=0.01, sway_hz=1.5):
    """Base path walking straight along x with a lateral sway y = A sin(2 pi f t)."""
    t = np.arange(int(round(duration_s / DT)) + 1) * DT
    return np.stack([speed_m_s * t, sway_m * np.sin(2 * np.pi * sway_hz * t)], axis=-1)


def test_sway_inflates_raw_path_length_but_not_distance():
    # 0.2 m/s for 50 s with 1 cm of lateral sway at 1.5 Hz (25 whole sway periods).
    # Raw length: the speed is v sqrt(1 + k^2 cos^2 wt), k = 2 pi f A / v = 0.4712, whose
    # mean over a period is the series 1 + k^2/4 - 3 k^4/64 + 5 k^6/256 - 175 k^8/16384
    # = 1.05341 (the "+5.5 %" to first order, k^2 / 4). After the 1 s moving average the
    # sway is scaled by |sinc(1.5)| = 0.2122, leaving +k^2 0.2122^2 / 4 = 0.25 %.
    xy = _swaying_walk()
    k2 = (2 * np.pi * 1.5 * 0.01 / 0.2) ** 2
    raw_factor = 1 + k2 / 4 - 3 * k2**2 / 64 + 5 * k2**3 / 256 - 175 * k2**4 / 16384
    assert path_length_m(xy) == pytest.approx(10.0 * raw_factor, rel=2e-4)
    residual = np.sin(1.5 * np.pi) / (1.5 * np.pi)
    assert distance_m(xy, DT) == pytest.approx(10.0 * (1 + k2 * residual**2 / 4), rel=2e-4)
    assert distance_m(xy, DT) == pytest.approx(10.0, rel=0.01)


def test_low_pass_keeps_a_straight_walk_and_both_end_points():
    # A straight walk at constant speed is its own moving average (the end reflection
    # continues the line), and the end points stay where they are even with sway.
    t = np.arange(301) * DT
    straight = np.stack([0.3 * t + 1.0, -0.1 * t], axis=-1)
    np.testing.assert_allclose(low_passed_path(straight, DT), straight, atol=1e-12)
    assert distance_m(straight, DT) == pytest.approx(np.hypot(0.3, 0.1) * 6.0)
    swaying = _swaying_walk(duration_s=6.0, sway_hz=1.3)
    smooth = low_passed_path(swaying, DT)
    np.testing.assert_allclose(smooth[[0, -1]], swaying[[0, -1]], atol=1e-12)


def test_distance_follows_a_slowly_turning_path():
    # 0.2 m/s on a circle of radius 4 m (yaw rate 0.05 rad/s) for 50 s: arc 10 m. The 1 s
    # average pulls points inward by about (v W)^2 / (24 R) = 0.4 mm: length -1e-4 relative.
    t = np.arange(2501) * DT
    theta = 0.05 * t
    xy = 4.0 * np.stack([np.sin(theta), 1 - np.cos(theta)], axis=-1)
    assert distance_m(xy, DT) == pytest.approx(10.0, rel=5e-4)


def test_distance_window_zero_is_the_raw_path_and_batches():
    xy = np.stack([_swaying_walk(duration_s=4.0), _swaying_walk(duration_s=4.0, sway_m=0.0)])
    np.testing.assert_allclose(distance_m(xy, DT, window_s=0.0), path_length_m(xy))
    assert distance_m(xy, DT).shape == (2,)
    with pytest.raises(ValueError):
        distance_m(xy, DT, window_s=-1.0)


def test_constant_power_energy():
    # 12 joints at 0.5 W for 50 s (2500 samples): 12 x 0.5 x 50 = 300 J.
    power = np.full((2500, 12), 0.5)
    assert mech_energy_j(power, DT) == pytest.approx(300.0)
    assert total_energy_j(power, DT) == pytest.approx(300.0)


def test_sinusoid_over_whole_periods_integrates_to_mean():
    # P = 2 (1 + sin(2 pi f t)), f = 1 Hz, 10 s: the sine's samples over whole periods sum
    # to 0, so E = 2 W x 10 s per joint; 3 joints -> 60 J.
    t = np.arange(500) * DT
    p = 2.0 * (1 + np.sin(2 * np.pi * 1.0 * t))
    power = np.stack([p, p, p], axis=-1)
    assert mech_energy_j(power, DT) == pytest.approx(60.0)


def test_energy_batches_and_rejects_bad_dt():
    power = np.ones((2, 10, 12))
    power[1] *= 2
    np.testing.assert_allclose(mech_energy_j(power, 0.1), [12.0, 24.0])
    with pytest.raises(ValueError):
        mech_energy_j(power, 0.0)
    with pytest.raises(ValueError):
        mech_energy_j(np.ones(10), 0.1)  # no joint axis


def test_mcot_of_the_report_table_example():
    # docs/conventions.md, "Power-table semantics":
    # 2.27 W x 50 s / (13.5 kg x 1.62 m/s^2 x 10.6 m) = 0.49.
    assert mcot(2.27 * 50, 13.5, 1.62, 10.6) == pytest.approx(113.5 / 231.822, rel=1e-6)
    assert mcot(2.27 * 50, 13.5, 1.62, 10.6) == pytest.approx(0.49, abs=0.005)


def test_mcot_undefined_without_distance():
    out = mcot(np.array([10.0, 10.0]), 13.5, 1.62, np.array([0.0, 1.0]))
    assert np.isnan(out[0]) and out[1] == pytest.approx(10 / (13.5 * 1.62))
    with pytest.raises(ValueError):
        mcot(1.0, 0.0, 1.62, 1.0)


def test_tracking_error_perfect_and_standing():
    cmd = np.tile([0.2, 0.1], (100, 1))
    assert tracking_error(cmd, cmd) == pytest.approx(0.0)
    assert tracking_error(cmd, np.zeros_like(cmd)) == pytest.approx(1.0)


def test_tracking_error_half_speed_and_sideways():
    cmd = np.tile([0.4, 0.0], (10, 1))
    half = np.tile([0.2, 0.0], (10, 1))
    assert tracking_error(cmd, half) == pytest.approx(0.5)
    # Right speed, wrong direction (90 degrees): |(0.4, 0) - (0, 0.4)| / 0.4 = sqrt(2).
    side = np.tile([0.0, 0.4], (10, 1))
    assert tracking_error(cmd, side) == pytest.approx(np.sqrt(2))


def test_tracking_error_skips_zero_command():
    # 5 standing samples (skipped, whatever the robot does) + 5 at half speed.
    cmd = np.zeros((10, 2))
    cmd[5:, 0] = 0.2
    vel = np.zeros((10, 2))
    vel[:5, 0] = 0.3
    vel[5:, 0] = 0.1
    assert tracking_error(cmd, vel) == pytest.approx(0.5)
    assert np.isnan(tracking_error(np.zeros((4, 2)), np.ones((4, 2))))


def test_net_tracking_error():
    # Report: 10.6 m covered for 10 m commanded -> 6 %.
    assert net_tracking_error(10.6, 10.0) == pytest.approx(0.06)
    assert net_tracking_error(9.5, 10.0) == pytest.approx(0.05)
    with pytest.raises(ValueError):
        net_tracking_error(1.0, 0.0)


def test_commanded_distance_of_slow_traversal():
    # 0.2 m/s for 50 s at 50 Hz -> 10 m, also when the command rotates in the base frame.
    t = np.arange(2500) * DT
    cmd = 0.2 * np.stack([np.cos(0.05 * t), np.sin(0.05 * t)], axis=-1)
    assert commanded_distance_m(cmd, DT) == pytest.approx(10.0)


def test_traversal_metrics_on_slow_synthetic_walk():
    # Robot walks straight at 0.19 m/s under a 0.2 m/s command for 50 s, 12 joints at a
    # constant 2.27/12 W mechanical and 7.96/12 W total.
    T = 2500
    xy = np.stack([0.19 * np.arange(T) * DT, np.zeros(T)], axis=-1)
    cmd = np.tile([0.2, 0.0], (T, 1))
    vel = np.tile([0.19, 0.0], (T, 1))
    mech = np.full((T, 12), 2.27 / 12)
    total = np.full((T, 12), 7.96 / 12)
    m = traversal_metrics(xy, mech, total, cmd, vel, DT)
    distance = 0.19 * (T - 1) * DT  # T samples span T - 1 steps
    assert m["distance_m"] == pytest.approx(distance)
    assert m["path_length_m"] == pytest.approx(distance)  # no sway: raw = low-passed
    assert m["mech_energy_j"] == pytest.approx(2.27 * 50)
    assert m["total_energy_j"] == pytest.approx(7.96 * 50)
    assert m["mcot"] == pytest.approx(2.27 * 50 / (13.5 * 1.62 * distance))
    assert m["tracking_error"] == pytest.approx(0.05)
    assert m["net_tracking_error"] == pytest.approx(abs(distance - 10.0) / 10.0)


def test_traversal_metrics_batch_and_length_checks():
    B, T = 3, 50
    xy = np.zeros((B, T, 2))
    xy[:, :, 0] = np.arange(T) * 0.1
    power = np.ones((B, T, 12))
    cmd = np.tile([5.0, 0.0], (B, T, 1))
    m = traversal_metrics(xy, power, power, cmd, cmd, 0.02, commanded_distance=4.9)
    for value in m.values():
        assert value.shape == (B,)
    np.testing.assert_allclose(m["net_tracking_error"], 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="samples"):
        traversal_metrics(xy[:, :-1], power, power, cmd, cmd, 0.02)
