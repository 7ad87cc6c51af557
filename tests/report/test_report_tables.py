"""Every entry of the report's tables on the hand-made record of conftest.py, derived by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from lunarexp.report import build_report
from lunarexp.report.tables import MAD_TO_SD, outliers_table, rollout_gait, student_t_quantile
from lunarexp.robot.model import LEGS


def stat(report, scenario, contact, metric):
    table = next(t for t in report.tables if t.name == f"traversal_{scenario}")
    row = table.data[(table.data["contact"] == contact) & (table.data["metric"] == metric)]
    assert len(row) == 1
    return row.iloc[0]


def table(report, name):
    return next(t for t in report.tables if t.name == name)


@pytest.fixture
def report(hand_db):
    return build_report(hand_db[1])


def test_joint_and_robot_power_stats_match_hand_sums(report):
    # rigid slow: 4 rollouts x the same 4 joint samples.
    # |torque| = {1, 2, 3, 4} x 4: mean 2.5, sd^2 = 4 (1.5^2 + 0.5^2 + 0.5^2 + 1.5^2) / 15 = 4/3.
    s = stat(report, "slow", "rigid", "abs_torque")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx((16, 2.5, math.sqrt(4 / 3), 4.0))
    # Mechanical power per robot: step 0 = 1 + 1 = 2 W, step 1 = 3 + 1 = 4 W, 8 steps:
    # mean 3, sd^2 = 8 x 1^2 / 7.
    s = stat(report, "slow", "rigid", "mech_power")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx((8, 3.0, math.sqrt(8 / 7), 4.0))
    # Power loss per joint {0.5, 0.5, 1, 1.5} x 4: mean 0.875,
    # sd^2 = 4 (0.375^2 + 0.375^2 + 0.125^2 + 0.625^2) / 15 = 2.75 / 15.
    s = stat(report, "slow", "rigid", "power_loss")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx(
        (16, 0.875, math.sqrt(2.75 / 15), 1.5)
    )
    # Total power per robot: step 0 = 1.5 + 1.5 = 3 W, step 1 = 4 + 2.5 = 6.5 W:
    # mean 4.75, sd^2 = 8 x 1.75^2 / 7 = 3.5.
    s = stat(report, "slow", "rigid", "total_power")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx((8, 4.75, math.sqrt(3.5), 6.5))
    # soft = 2 x rigid sample for sample: means, sds and maxima double.
    s = stat(report, "slow", "soft", "total_power")
    assert (s["mean"], s["sd"], s["max"]) == pytest.approx((9.5, 2 * math.sqrt(3.5), 13.0))
    # soft_report (x3, 2 rollouts): |torque| {3, 6, 9, 12} x 2: mean 7.5,
    # sd^2 = 2 (4.5^2 + 1.5^2 + 1.5^2 + 4.5^2) / 7 = 90 / 7.
    s = stat(report, "slow", "soft_report", "abs_torque")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx(
        (8, 7.5, math.sqrt(90 / 7), 12.0)
    )
    # fast: 2 rigid rollouts, |torque| {1, 2, 3, 4} x 2: sd^2 = 2 x 5 / 7.
    s = stat(report, "fast", "rigid", "abs_torque")
    assert (s["n"], s["mean"], s["sd"]) == pytest.approx((8, 2.5, math.sqrt(10 / 7)))


def test_traversal_metrics_match_hand_values(report):
    # rigid slow distances {1, 3, 3, 5}: mean 3, sd^2 = (4 + 0 + 0 + 4) / 3, max 5.
    s = stat(report, "slow", "rigid", "distance_m")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx((4, 3.0, math.sqrt(8 / 3), 5.0))
    # total energy = 100 + 10 d: mean 130, sd 10 x sqrt(8/3), max 150.
    s = stat(report, "slow", "rigid", "total_energy_j")
    assert (s["mean"], s["sd"], s["max"]) == pytest.approx((130.0, 10 * math.sqrt(8 / 3), 150.0))
    s = stat(report, "slow", "soft", "mcot")
    assert (s["mean"], s["sd"], s["max"]) == pytest.approx((1.0, 0.0, 1.0))
    # One soft slow traversal of four fell (seed 1, index 1); none in fast.
    assert stat(report, "slow", "soft", "fell")["mean"] == pytest.approx(0.25)
    assert stat(report, "fast", "soft", "fell")["mean"] == 0.0
    s = stat(report, "fast", "soft", "distance_m")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx((2, 10.0, math.sqrt(2), 11.0))


def test_traversal_table_display_labels_every_row_and_orders_rigid_first(report):
    display = table(report, "traversal_slow").display
    assert list(display.columns[:2]) == ["rigid mean ± sd", "rigid max"]
    assert display.loc["Absolute joint torque (Nm, per joint)", "rigid mean ± sd"] == "2.5 ± 1.15"
    assert display.loc["Total power (W, per robot)", "soft max"] == "13"
    assert display.loc["Fell (fraction of traversals)", "soft mean ± sd"] == "0.25 (1/4)"
    assert display.loc["Diverged (fraction of traversals)", "rigid mean ± sd"] == "0.25 (1/4)"
    assert display.loc["Diverged (fraction of traversals)", "soft mean ± sd"] == "0 (0/4)"
    assert display.loc["Diverged (fraction of traversals)", "soft_report mean ± sd"] == "n/a"
    assert display.loc["Traversals (n)", "soft_report mean ± sd"] == "2"
    for label in display.index[:-3]:
        assert any(k in label for k in ("per joint", "per robot", "per traversal")), label
    assert [t.name for t in report.tables] == [
        "traversal_slow",
        "traversal_fast",
        "gait",
        "seeds",
        "outliers",
    ]


def test_seeds_table_welch_interval_by_hand(report):
    data = table(report, "seeds").data
    slow = data[(data["scenario"] == "slow") & (data["metric"] == "distance_m")].set_index(
        "contact"
    )
    # Per-run means: rigid 2 (seed 0) and 4 (seed 1); soft 1 and 3; soft_report 6 (1 run).
    assert (
        slow.loc["rigid", "mean"],
        slow.loc["rigid", "sd"],
        slow.loc["rigid", "n_seeds"],
    ) == pytest.approx((3.0, math.sqrt(2), 2))
    assert slow.loc["soft_report", "n_seeds"] == 1 and math.isnan(slow.loc["soft_report", "sd"])
    # Welch: s^2/n = 2/2 = 1 for both, se = sqrt 2, df = (1 + 1)^2 / (1/1 + 1/1) = 2;
    # t_{0.975, 2} = 4.3027 (Student's table), half width 4.3027 sqrt 2 = 6.0849.
    diff = slow.loc["rigid - soft"]
    assert diff["diff"] == pytest.approx(1.0)
    assert diff["welch_df"] == pytest.approx(2.0)
    assert (diff["ci_low"], diff["ci_high"]) == pytest.approx((1 - 6.0849, 1 + 6.0849), abs=1e-3)
    display = table(report, "seeds").display
    distance = ("slow", "Distance (m, per traversal)")
    assert display.loc[distance, "rigid - soft_report [95 % CI]"] == "n/a (1 seed)"
    assert display.loc[distance, "rigid mean ± sd (n seeds)"] == "3 ± 1.41 (2)"
    # Mean mechanical power per robot: 3 W in every rigid run and 6 W in every soft run:
    # zero spread, so the interval is the point -3.
    power = data[(data["scenario"] == "slow") & (data["metric"] == "mech_power")].set_index(
        "contact"
    )
    assert (power.loc["rigid - soft", "ci_low"], power.loc["rigid - soft", "ci_high"]) == (
        -3.0,
        -3.0,
    )


def test_gait_table_trot_on_rigid_and_standing_on_soft(report):
    gait = table(report, "gait").data.set_index(["scenario", "contact"])
    rigid = gait.loc[("slow", "rigid")]
    # Period 4 steps of 0.02 s: duty 2/4, 1 / 0.08 s = 12.5 Hz, touchdowns 4 steps x 0.025 m
    # = 0.1 m apart, swing apex 0.05 m above the touchdown point, stance slip 0.01 m/s.
    assert (
        rigid["duty_factor"],
        rigid["stride_frequency_hz"],
        rigid["stride_length_m"],
        rigid["swing_height_m"],
        rigid["slip_m_s"],
    ) == pytest.approx((0.5, 12.5, 0.1, 0.05, 0.01))
    assert (rigid["gait"], rigid["gait_count"], rigid["traversals"]) == ("trot", 4, 4)
    soft = gait.loc[("slow", "soft")]
    assert soft["duty_factor"] == 1.0 and soft["gait"] == "standing"
    assert math.isnan(soft["stride_length_m"])
    display = table(report, "gait").display
    assert display.loc[("slow", "rigid"), "Most common gait"] == "trot (4/4)"
    assert display.loc[("slow", "soft"), "Stride length (m)"] == "n/a"


def test_no_outliers_in_the_even_hand_record(report):
    # Groups like {110, 130, 130, 150} J: median 130, MAD 10 -> threshold 130 + 3 x 14.8 J.
    assert table(report, "outliers").data.empty


def test_planted_outlier_is_listed_with_its_replay_keys():
    energies = [10.0, 11.0, 9.0, 10.0, 10.5, 9.5, 50.0]
    rollouts = pd.DataFrame(
        {
            "rollout_id": range(1, 8),
            "run_id": 3,
            "contact": "soft",
            "seed": 4,
            "scenario": "fast",
            "traversal_index": range(7),
            "eval_seed": 99,
            "total_energy_j": energies,
        }
    )
    partials = pd.DataFrame({"rollout_id": range(1, 8), "total_power_max": [5.0] * 6 + [5.3]})
    found = outliers_table(rollouts, partials).data
    # median 10, |x - 10| = {0, 1, 1, 0, .5, .5, 40} -> MAD 0.5; threshold 10 + 3 x 1.4826 x 0.5
    # = 12.22 J (above 10 + 5 % of 10 = 10.5).
    assert len(found) == 2
    energy = found[found["metric"] == "total_energy_j"].iloc[0]
    assert (
        energy["rollout_id"],
        energy["traversal_index"],
        energy["eval_seed"],
        energy["seed"],
    ) == (7, 6, 99, 4)
    assert energy["threshold"] == pytest.approx(10 + 3 * MAD_TO_SD * 0.5)
    # Peak power: six equal values (MAD 0), so the threshold is 5 % over the median, 5.25 W.
    power = found[found["metric"] == "total_power_max"].iloc[0]
    assert power["rollout_id"] == 7 and power["threshold"] == pytest.approx(5.25)


def test_a_saturated_peak_lists_no_traversal_a_hair_above_it():
    # A peak pinned at a ceiling, as the soil policies' peak total power at 138.8 W: MAD
    # 0.01 W, so 3 MAD alone would list 139.4 W; it is 0.4 % above the median, under 5 %.
    peaks = [138.80, 138.81, 138.82, 138.80, 138.83, 138.81, 139.40]
    rollouts = pd.DataFrame(
        {
            "rollout_id": range(1, 8),
            "run_id": 1,
            "contact": "soft",
            "seed": 0,
            "scenario": "slow",
            "traversal_index": range(7),
            "eval_seed": 1,
            "total_energy_j": 100.0,
        }
    )
    partials = pd.DataFrame({"rollout_id": range(1, 8), "total_power_max": peaks})
    assert outliers_table(rollouts, partials).data.empty


@pytest.mark.parametrize(
    ("df", "expected"),
    # Student t 0.975 quantiles, e.g. Abramowitz & Stegun table 26.10.
    [(1, 12.7062), (2, 4.3027), (5, 2.5706), (10, 2.2281), (30, 2.0423), (1e6, 1.9600)],
)
def test_student_t_quantile_matches_table(df, expected):
    assert student_t_quantile(0.975, df) == pytest.approx(expected, abs=1e-4)


def test_student_t_quantile_tails_and_symmetry():
    assert student_t_quantile(0.995, 10) == pytest.approx(3.1693, abs=1e-4)
    assert student_t_quantile(0.025, 5) == pytest.approx(-2.5706, abs=1e-4)
    # df = 1 is the Cauchy distribution: quantile tan(pi (p - 1/2)).
    assert student_t_quantile(0.9, 1) == pytest.approx(math.tan(0.4 * math.pi), rel=1e-9)
    # df = 2 has the closed form t = (2p - 1) sqrt(2 / (4 p (1 - p))).
    p = 0.99
    assert student_t_quantile(p, 2) == pytest.approx(
        (2 * p - 1) * math.sqrt(2 / (4 * p * (1 - p))), rel=1e-9
    )


def test_gait_of_unflagged_samples_uses_the_one_stance_rule():
    # Foot samples without stored contact flags (NULL): stance comes from the force by the
    # stance rule, the same whatever the contact model. A robot standing on 5.47 N per foot
    # with one reading in four dropping to 0 N (contact flicker, 12.5 Hz under a single
    # threshold) takes no strides.
    steps = np.arange(200)
    rows = [
        {
            "step": t,
            "foot": f"{leg}_foot",
            "contact": None,
            "normal_force_n": 0.0 if t % 4 == 3 else 5.47,
            "slip_speed_m_s": 0.0,
            "foot_x_m": 0.0,
            "foot_y_m": 0.0,
            "foot_z_m": 0.0,
        }
        for t in steps
        for leg in LEGS
    ]
    summary = rollout_gait(pd.DataFrame(rows), 0.02)
    assert summary["gait"] == "standing" and summary["duty_factor"] == 1.0
    assert math.isnan(summary["stride_frequency_hz"]) and math.isnan(summary["stride_length_m"])


def test_totals_without_p_elec_subtract_the_drives_constant_draw(report):
    # DT50M's 0.748 W per joint: rigid slow has 2 joints per step and 4 joint samples of
    # 0.02 s per traversal (conftest), so each joint loss drops by 0.748 W, each robot
    # step by 1.496 W and each traversal's energy by 4 x 0.748 x 0.02 = 0.05984 J; sds stay.
    s = stat(report, "slow", "rigid", "power_loss_no_elec")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx(
        (16, 0.875 - 0.748, math.sqrt(2.75 / 15), 1.5 - 0.748)
    )
    s = stat(report, "slow", "rigid", "total_power_no_elec")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx(
        (8, 4.75 - 1.496, math.sqrt(3.5), 6.5 - 1.496)
    )
    s = stat(report, "slow", "rigid", "total_energy_no_elec_j")
    assert (s["n"], s["mean"], s["sd"], s["max"]) == pytest.approx(
        (4, 130.0 - 0.05984, 10 * math.sqrt(8 / 3), 150.0 - 0.05984)
    )
    display = table(report, "traversal_slow").display
    assert display.loc["Total power without P_elec (W, per robot)", "rigid max"] == "5"


def test_bottomed_fraction_is_summarised_next_to_the_outcome_flags(tmp_path):
    from sqlalchemy import insert

    from lunarexp.db import Run, open_db, store_rollout

    engine = open_db(f"sqlite:///{tmp_path / 'b.db'}")
    with engine.begin() as conn:
        run_id = conn.execute(
            insert(Run.__table__).returning(Run.__table__.c.id),
            [
                {
                    "config_hash": "soft-0",
                    "contact": "soft",
                    "seed": 0,
                    "status": "completed",
                    "config": {},
                }
            ],
        ).scalar_one()
    joints = {
        "step": np.array([0, 1]),
        "joint": np.array(["fl_yaw"] * 2, dtype=object),
        "joint_kind": np.array(["yaw"] * 2, dtype=object),
        "torque_nm": np.array([1.0, 2.0]),
        "power_mech_w": np.array([1.0, 1.0]),
        "power_loss_w": np.array([1.0, 1.0]),
    }
    for index, fraction in enumerate((0.25, 0.75)):
        store_rollout(
            engine,
            {
                "run_id": run_id,
                "scenario": "slow",
                "index": index,
                "dt_s": 0.02,
                "duration_s": 0.04,
                "total_energy_j": 1.0,
                "fell": False,
                "diverged": False,
                "bottomed_fraction": fraction,
            },
            joints,
        )
    display = table(build_report(engine, gait=False), "traversal_slow").display
    labels = list(display.index)
    row = "Bottomed (fraction of foot samples on the ground under the soil, per traversal)"
    assert labels.index(row) + 1 == labels.index("Fell (fraction of traversals)")
    # mean 0.5, sd sqrt((0.25^2 + 0.25^2) / 1) = 0.354, max 0.75
    assert (display.loc[row, "soft mean ± sd"], display.loc[row, "soft max"]) == (
        "0.5 ± 0.354",
        "0.75",
    )
