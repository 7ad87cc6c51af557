"""Gait analysis (lunarexp.analysis.gait) on synthetic footfall patterns whose parameters are
known."""

import numpy as np
import pytest

from lunarexp.analysis.gait import (
    SOFT_CONTACT_THRESHOLD_N,
    StanceRule,
    classify_gait,
    contact_from_force,
    drop_short_phases,
    duty_factor,
    gait_summary,
    phase_coherence,
    phase_offsets,
    slip_m_s,
    stance_from_force,
    static_foot_load_n,
    stride_frequency_hz,
    stride_length_m,
    swing_clearance_m,
    swing_height_m,
)

DT = 0.02
PERIOD = 25  # samples per stride: 0.5 s at 50 Hz -> 2 Hz
STANCE = 15  # samples in stance per stride -> duty 0.6


def footfalls(offsets, n_t=500, period=PERIOD, stance=STANCE, jitter=None):
    """(T, 4) contact: foot f touches down at samples period (k + offsets[f]) (+ jitter)
    and stays down for ``stance`` samples."""
    contact = np.zeros((n_t, len(offsets)), dtype=bool)
    for f, off in enumerate(offsets):
        for k in range(-1, n_t // period + 2):
            td = k * period + int(round(off * period))
            if jitter is not None:
                td += int(jitter[f, k + 1])
            contact[max(td, 0) : max(td + stance, 0), f] = True
    return contact


def test_soft_threshold_is_five_percent_of_static_foot_load():
    # 13.5 kg x 1.62 m/s^2 / 4 feet = 5.4675 N; 5 % of it = 0.273 N.
    assert static_foot_load_n() == pytest.approx(5.4675)
    assert SOFT_CONTACT_THRESHOLD_N == pytest.approx(0.05 * 13.5 * 1.62 / 4)


def test_contact_threshold_and_hysteresis():
    force = np.array([0.0, 0.5, 0.2, 0.1, 0.5, 0.05])[:, None]
    plain = contact_from_force(force, threshold_n=0.3)
    np.testing.assert_array_equal(plain[:, 0], [False, True, False, False, True, False])
    # Enter above 0.3 N, leave below 0.15 N: the dip to 0.2 N stays in stance.
    held = contact_from_force(force, threshold_n=0.3, release_n=0.15)
    np.testing.assert_array_equal(held[:, 0], [False, True, True, False, True, False])
    with pytest.raises(ValueError):
        contact_from_force(force, threshold_n=0.3, release_n=0.4)


def test_hysteresis_keeps_batch_and_foot_axes():
    force = np.zeros((2, 6, 4))
    force[1, 1:4, 2] = [1.0, 0.2, 1.0]
    held = contact_from_force(force, threshold_n=0.3, release_n=0.1)
    assert held.shape == (2, 6, 4)
    assert held.sum() == 3 and held[1, 1:4, 2].all()


def test_stance_thresholds_are_fractions_of_the_static_foot_load():
    # Touch down above 20 % and lift off below 10 % of 13.5 x 1.62 / 4 = 5.47 N (rounded).
    rule = StanceRule()
    assert rule.touchdown_n == pytest.approx(0.2 * static_foot_load_n(), abs=0.01)
    assert rule.liftoff_n == pytest.approx(0.1 * static_foot_load_n(), abs=0.01)
    with pytest.raises(ValueError):
        StanceRule(touchdown_n=0.5, liftoff_n=0.6)
    with pytest.raises(ValueError):
        StanceRule(min_swing_s=-0.02)


def test_standing_robot_with_contact_flicker_takes_no_strides():
    # All four feet carry their 5.47 N share. On fl and fr one reading in four drops to 0 N
    # (a rigid foot bouncing off the ground for a step): the old single threshold saw a
    # touchdown every 4 x 0.02 s = 12.5 Hz. On rl and rr two readings in nine drop out:
    # 1 / 0.18 s = 5.6 Hz. Both gaps are shorter than min_swing_s (3 samples).
    force = np.full((500, 4), static_foot_load_n())
    force[3::4, :2] = 0.0
    force[5::9, 2:] = 0.0
    force[6::9, 2:] = 0.0
    old = contact_from_force(force, SOFT_CONTACT_THRESHOLD_N)
    np.testing.assert_allclose(stride_frequency_hz(old, DT), [12.5, 12.5, 50 / 9, 50 / 9])
    contact = stance_from_force(force, DT)
    assert contact.all()
    assert np.isnan(stride_frequency_hz(contact, DT)).all()
    foot_pos = np.zeros((500, 4, 3))
    summary = gait_summary(contact, foot_pos, np.zeros((500, 4)), DT)
    assert summary["gait"] == "standing" and np.isnan(summary["stride_length_m"])


def test_foot_dragging_through_the_soil_surface_is_not_stance():
    # A swinging foot that drags through the top centimetre feels 0.3-0.9 N of lift
    # (above the old 0.27 N threshold, below the 1.1 N touchdown level); then a real
    # stance at 5 N whose load dips to 0.7 N mid-stance (above the 0.55 N lift-off level).
    drag = 0.6 + 0.3 * np.sin(np.arange(20))
    stance = np.full(15, 5.0)
    stance[7] = 0.7
    force = np.concatenate([drag, stance, np.zeros(10)])[:, None]
    contact = stance_from_force(force, DT)[:, 0]
    np.testing.assert_array_equal(contact, (np.arange(45) >= 20) & (np.arange(45) < 35))
    assert contact_from_force(force, SOFT_CONTACT_THRESHOLD_N)[:20, 0].all()


def test_short_graze_in_a_swing_is_not_a_step():
    # A 2-sample touch (0.04 s < min_stance_s = 0.06 s) inside a 20-sample swing is dropped;
    # a 3-sample stance is kept.
    c = np.ones((60, 1), bool)
    c[10:30] = False
    c[18:20] = True
    c[40:50] = False
    c[44:47] = True
    out = drop_short_phases(c, min_stance_steps=3, min_swing_steps=3)[:, 0]
    expected = np.ones(60, bool)
    expected[10:30] = False
    expected[40:44] = False
    expected[47:50] = False
    np.testing.assert_array_equal(out, expected)


def test_stance_rule_keeps_a_real_trot_and_the_batch_axes():
    # 15 samples of 6 N stance, 10 of 0 N swing per stride: the rule changes nothing, and
    # a batch of two traces gives each its own flags. (From sample 12 no phase is cut
    # shorter than 3 samples by the start of the trace; a shorter one would be absorbed.)
    contact = footfalls([0.0, 0.5, 0.5, 0.0])[12:]
    force = np.where(contact, 6.0, 0.0)
    np.testing.assert_array_equal(stance_from_force(force, DT), contact)
    batch = np.stack([force, np.full_like(force, 6.0)])
    out = stance_from_force(batch, DT)
    assert out.shape == (2,) + force.shape
    np.testing.assert_array_equal(out[0], contact)
    assert out[1].all()


def test_duty_and_stride_frequency_exact_on_square_waves():
    # 15 of every 25 samples in stance: duty 0.6; one touchdown per 25 x 0.02 s: 2 Hz.
    contact = footfalls([0.0, 0.5, 0.5, 0.0])
    np.testing.assert_allclose(duty_factor(contact), 0.6)
    np.testing.assert_allclose(stride_frequency_hz(contact, DT), 2.0)


def test_stride_frequency_needs_two_touchdowns():
    contact = np.ones((100, 4), dtype=bool)
    contact[40:50, 1] = False  # one lift-off, one touchdown
    assert np.isnan(stride_frequency_hz(contact, DT)).all()


def test_stride_length_of_foot_moving_at_constant_speed():
    # Foot moving at 0.2 m/s: touchdowns 0.5 s apart are 0.1 m apart.
    contact = footfalls([0.0, 0.5, 0.5, 0.0])
    t = np.arange(len(contact)) * DT
    pos = np.zeros(contact.shape + (3,))
    pos[..., 0] = 0.2 * t[:, None]
    np.testing.assert_allclose(stride_length_m(contact, pos), 0.1)


def test_stride_length_of_planted_foot_stepping_diagonally():
    # Foot still in stance, jumps (0.06, 0.08) m at each touchdown: 0.1 m strides.
    contact = footfalls([0.0, 0.25, 0.5, 0.75])
    n_td = np.cumsum(np.vstack([np.zeros((1, 4)), ~contact[:-1] & contact[1:]]), axis=0)
    pos = np.stack([0.06 * n_td, 0.08 * n_td, np.zeros_like(n_td)], axis=-1)
    np.testing.assert_allclose(stride_length_m(contact, pos), 0.1)


def test_swing_height_of_half_sine_arc_on_raised_ground():
    # Ground at z = 0.3 m; each 10-sample swing (j = 0..9) follows z = 0.3 + 0.04 sin(pi s)
    # with s = (j + 1) / 11, so the highest samples sit at s = 5/11 and 6/11:
    # swing height 0.04 sin(5 pi / 11) above the touchdown at z = 0.3 m.
    contact = footfalls([0.0, 0.5, 0.5, 0.0])
    z = np.full(contact.shape, 0.3)
    for f in range(4):
        c = contact[:, f]
        lift = np.flatnonzero(c[:-1] & ~c[1:]) + 1
        for lo in lift:
            n = PERIOD - STANCE
            s = (np.arange(n) + 1) / (n + 1)
            seg = slice(lo, min(lo + n, len(c)))
            z[seg, f] = 0.3 + 0.04 * np.sin(np.pi * s[: seg.stop - seg.start])
    pos = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=-1)
    np.testing.assert_allclose(swing_height_m(contact, pos), 0.04 * np.sin(5 * np.pi / 11))


def test_swing_clearance_subtracts_the_sinkage_at_touchdown():
    # One foot sunk 20 mm at each touchdown (its lowest point 20 mm below the soil surface)
    # rises 50 mm above that touchdown height in swing: it clears the surface by 30 mm. A
    # foot that rises 15 mm out of a 20 mm sink never leaves the soil: -5 mm. Rigid ground
    # (no sinkage) clears by the whole rise.
    contact = np.ones((40, 4), dtype=bool)
    contact[10:20] = False  # one completed swing, touchdown at sample 20
    z = np.zeros((40, 4))
    z[14, :] = [0.05, 0.015, 0.05, 0.05]
    pos = np.stack([np.zeros_like(z), np.zeros_like(z), z], axis=-1)
    sink = np.full((40, 4), 0.02)
    sink[:, 3] = np.nan
    np.testing.assert_allclose(swing_clearance_m(contact, pos, sink), [0.03, -0.005, 0.03, 0.05])
    np.testing.assert_allclose(swing_clearance_m(contact, pos), swing_height_m(contact, pos))


def test_swing_height_is_nan_without_completed_swing():
    contact = np.ones((50, 4), dtype=bool)
    contact[45:, :] = False  # lifts off, never lands again
    assert np.isnan(swing_height_m(contact, np.zeros((50, 4, 3)))).all()


def test_slip_counts_stance_samples_only():
    contact = footfalls([0.0, 0.5, 0.5, 0.0])
    vel = np.zeros(contact.shape + (3,))
    vel[contact] = [0.03, 0.04, -0.5]  # horizontal 0.05 m/s; vertical ignored
    vel[~contact] = [1.0, 0.0, 0.0]  # swing speed must not count
    np.testing.assert_allclose(slip_m_s(contact, vel), 0.05)
    speeds = np.where(contact, 0.05, 1.0)
    np.testing.assert_allclose(slip_m_s(contact, speeds), 0.05)


GAITS = {
    "trot": [0.0, 0.5, 0.5, 0.0],
    "pace": [0.0, 0.5, 0.0, 0.5],
    "bound": [0.0, 0.0, 0.5, 0.5],
    "pronk": [0.0, 0.0, 0.0, 0.0],
    "walk": [0.0, 0.5, 0.75, 0.25],  # lateral sequence: LF, RH, RF, LH
}


@pytest.mark.parametrize("name, offsets", GAITS.items())
def test_classifier_names_synthetic_gaits(name, offsets):
    # Walks use duty 0.75 (three feet down), the others 0.6.
    stance = 19 if name == "walk" else STANCE
    contact = footfalls(offsets, stance=stance)
    found = phase_offsets(contact)
    # 0.5 x 25 = 12.5 rounds to 12 or 13 samples: within 0.02 cycles.
    np.testing.assert_allclose(_circ(found - np.array(offsets)), 0.0, atol=0.02 + 1e-12)
    assert classify_gait(found, duty_factor(contact), coherence=phase_coherence(contact)) == name


def test_diagonal_sequence_walk_is_walk():
    # LF, LH, RF, RH a quarter cycle apart.
    assert classify_gait(np.array([0.0, 0.5, 0.25, 0.75]), 0.75) == "walk"


def test_classifier_tolerates_touchdown_jitter():
    # +-2 samples on a 50-sample stride: at most 0.04 cycles off, within the 0.1 tolerance.
    rng = np.random.default_rng(0)
    jitter = rng.integers(-2, 3, size=(4, 40))
    contact = footfalls(GAITS["trot"], n_t=1000, period=50, stance=30, jitter=jitter)
    gait = classify_gait(
        phase_offsets(contact), duty_factor(contact), coherence=phase_coherence(contact)
    )
    assert gait == "trot"


def test_random_footfalls_are_irregular():
    rng = np.random.default_rng(1)
    contact = np.repeat(rng.random((50, 4)) < 0.6, 10, axis=0)
    gait = classify_gait(
        phase_offsets(contact), duty_factor(contact), coherence=phase_coherence(contact)
    )
    assert gait == "irregular"


def test_feet_at_different_frequencies_are_incoherent():
    contact = footfalls(GAITS["trot"])
    contact[:, 3] = footfalls([0.0], period=36, stance=20)[:, 0]  # rr at 1.39 Hz
    assert phase_coherence(contact)[3] < 0.8
    gait = classify_gait(
        phase_offsets(contact), duty_factor(contact), coherence=phase_coherence(contact)
    )
    assert gait == "irregular"


def test_offsets_between_templates_are_irregular():
    # fr half-way between pronk (0) and trot (0.5) phase: 0.25 from both.
    assert classify_gait(np.array([0.0, 0.25, 0.5, 0.0]), 0.6) == "irregular"


def test_standing_and_no_gait():
    on = np.ones((100, 4), dtype=bool)
    assert classify_gait(phase_offsets(on), duty_factor(on)) == "standing"
    off = np.zeros((100, 4), dtype=bool)
    assert classify_gait(phase_offsets(off), duty_factor(off)) == "no gait"
    # One foot never lifts: it has no phase.
    lame = footfalls(GAITS["trot"])
    lame[:, 2] = True
    assert np.isnan(phase_offsets(lame)[2])
    assert classify_gait(phase_offsets(lame), duty_factor(lame)) == "irregular"


def test_phase_offsets_batch_shape():
    batch = np.stack([footfalls(GAITS["trot"]), footfalls(GAITS["bound"])])
    offsets = phase_offsets(batch)
    assert offsets.shape == (2, 4)
    np.testing.assert_allclose(_circ(offsets[1] - GAITS["bound"]), 0.0, atol=0.02 + 1e-12)


def test_gait_summary_of_synthetic_trot():
    contact = footfalls(GAITS["trot"])
    t = np.arange(len(contact)) * DT
    pos = np.zeros(contact.shape + (3,))
    pos[..., 0] = 0.2 * t[:, None]
    summary = gait_summary(contact, pos, np.zeros(contact.shape), DT)
    assert summary == {
        "duty_factor": pytest.approx(0.6),
        "stride_length_m": pytest.approx(0.1),
        "stride_frequency_hz": pytest.approx(2.0),
        "swing_height_m": pytest.approx(0.0),
        "swing_clearance_m": pytest.approx(0.0),
        "slip_m_s": pytest.approx(0.0),
        "gait": "trot",
    }


def _circ(d):
    d = np.mod(d, 1.0)
    return np.minimum(d, 1.0 - d)


def test_foot_order_is_named_not_assumed():
    # A trot recorded in the robot model's counter-clockwise leg order (fl, rl, rr, fr):
    # fl and rr land together, rl and fr half a cycle later.
    ccw = ("fl", "rl", "rr", "fr")
    contact = footfalls([0.0, 0.5, 0.0, 0.5])
    offsets = phase_offsets(contact, feet=ccw)
    duty = duty_factor(contact)
    assert classify_gait(offsets, duty, feet=ccw) == "trot"
    # Read in the default order (fl, fr, rl, rr) the same columns look like a pace.
    assert classify_gait(offsets, duty) == "pace"
    # fl as the reference wherever it sits: fl in column 2 here.
    moved = contact[:, [1, 2, 0, 3]]
    np.testing.assert_allclose(phase_offsets(moved, feet=("rl", "rr", "fl", "fr"))[2], 0.0)
    with pytest.raises(ValueError, match="permutation"):
        phase_offsets(contact, feet=("a", "b", "c", "d"))
