"""The publication's two traversal tables (package data) and ours beside them
(``lunarexp-report --published``), on the hand-made record of conftest.py."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

import pytest

from lunarexp.analysis.power import DT50M
from lunarexp.cli.report import main
from lunarexp.report import build_report, published_tables
from lunarexp.report.published import (
    DATA_FILE,
    PUBLISHED_METRICS,
    PUBLISHED_SOURCE,
    PUBLISHED_TRAVERSALS,
)

ROOT = Path(__file__).resolve().parents[2]


def test_published_tables_are_package_data_with_their_source():
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-data"
    ]["lunarexp.report"]
    assert any(fnmatch.fnmatch(DATA_FILE, glob) for glob in package_data)
    assert PUBLISHED_SOURCE["title"] == (
        "Locomotion analysis of a quadruped interacting with the lunar granular surface"
    )
    assert set(PUBLISHED_TRAVERSALS) == {
        (s, t) for s in ("slow", "fast") for t in ("rigid", "soft")
    }
    assert all(list(m) == list(PUBLISHED_METRICS) for m in PUBLISHED_TRAVERSALS.values())
    # Two cells copied as printed: fast soft total power 10.9 +- 9.0, max 107.
    assert tuple(PUBLISHED_TRAVERSALS[("fast", "soft")]["total_power"]) == (10.9, 9.0, 107.0)


@pytest.mark.parametrize(
    ("scenario", "terrain"),
    [("slow", "rigid"), ("slow", "soft"), ("fast", "rigid"), ("fast", "soft")],
)
def test_published_totals_read_per_robot_with_per_joint_loss_and_no_p_elec(scenario, terrain):
    t = PUBLISHED_TRAVERSALS[(scenario, terrain)]
    # Total power per robot = mechanical power per robot + 12 joints x loss per joint,
    # e.g. slow rigid 2.27 + 12 x 0.474 = 7.96 W (within the printed rounding, 3 %).
    assert t["total_power"].mean == pytest.approx(
        t["mech_power"].mean + 12 * t["power_loss"].mean, rel=0.03
    )
    # Every loss sample of the drive model includes P_elec = 0.748 W: a mean loss below it
    # means the tables leave P_elec out.
    assert t["power_loss"].mean < DT50M.p_elec_w


def test_published_mcot_is_mechanical_energy_over_lunar_weight_times_distance():
    # Slow rigid: 2.27 W x 50 s / (13.5 kg x 1.62 m/s^2 x 10.6 m) = 113.5 / 231.8 = 0.490.
    t = PUBLISHED_TRAVERSALS[("slow", "rigid")]
    assert 2.27 * 50 / (13.5 * 1.62 * 10.6) == pytest.approx(t["mcot"].mean, rel=0.02)


def _rows(table):
    return table.data.set_index(["scenario", "metric"])


def test_differences_beside_the_published_ones_on_the_hand_record(hand_db):
    tables = {t.name: t for t in published_tables(build_report(hand_db[1], gait=False))}
    assert set(tables) == {"published_soft", "published_soft_report"}
    soft = _rows(tables["published_soft"])
    # Pairs (scenario, seed, index): slow has 4, fast 2. Every soft rollout is the rigid one
    # with joint samples x 2 (conftest), distance 1 m shorter, MCOT 0.5 higher, energy
    # 100 + 10 d J, so each paired difference is the same in every pair (interval = point):
    # |torque| per joint: 2.5 -> 5 Nm; mechanical power per robot: 3 -> 6 W; loss per joint
    # without P_elec 0.875 -> 1.75 W (+0.875; P_elec cancels); total power per robot
    # 4.75 -> 9.5 W; distance -1 m; energy -10 J; MCOT 0.5 -> 1.0.
    expected = {
        "abs_torque": 2.5,
        "mech_power": 3.0,
        "power_loss": 0.875,
        "total_power": 4.75,
        "distance_m": -1.0,
        "total_energy_j": -10.0,
        "mcot": 0.5,
    }
    for scenario, pairs in (("slow", 4), ("fast", 2)):
        for metric, diff in expected.items():
            row = soft.loc[(scenario, metric)]
            assert (row["diff"], row["ci_low"], row["ci_high"], row["pairs"]) == pytest.approx(
                (diff, diff, diff, pairs)
            )
    # The rigid total power without P_elec: 4.75 W - 2 joints x 0.748 W = 3.254 W.
    assert soft.loc[("slow", "total_power"), "ours_rigid"] == pytest.approx(4.75 - 2 * 0.748)
    # Published soft - rigid: slow +0.103 +0.068 +0.55 -0.99 agree with + + + -, mech -0.26,
    # energy +27, MCOT -0.01 do not; fast torque +0.072, loss +0.04, energy -2 agree, mech
    # -0.56, distance +0.1, MCOT -0.063 do not, total power 10.9 - 10.9 = 0 has no sign.
    agrees = soft["sign_agrees"].to_dict()
    assert [m for (s, m), a in agrees.items() if s == "slow" and a] == [
        "abs_torque",
        "power_loss",
        "total_power",
        "distance_m",
    ]
    assert [m for (s, m), a in agrees.items() if s == "fast" and a] == [
        "abs_torque",
        "power_loss",
        "total_energy_j",
    ]
    assert agrees[("fast", "total_power")] is None
    assert tables["published_soft"].notes[0] == (
        "7 of 13 differences agree in sign (7 of them with a 95 % interval that excludes 0); "
        "1 not counted (no pairs, or a published difference of 0)."
    )


def test_paired_interval_of_soft_report_distance(hand_db):
    tables = {t.name: t for t in published_tables(build_report(hand_db[1], gait=False))}
    rows = _rows(tables["published_soft_report"])
    # soft_report seed 0 slow walks 6 and 6 m, rigid seed 0 1 and 3 m: differences 5 and 3,
    # mean 4, sd sqrt(2), se 1, t(0.975, 1 df) = 12.706: [-8.71, 16.7]. Published -0.99:
    # the signs disagree. No soft_report traversal is fast: no pairs.
    row = rows.loc[("slow", "distance_m")]
    assert (row["diff"], row["ci_low"], row["ci_high"]) == pytest.approx(
        (4.0, 4.0 - 12.7062, 4.0 + 12.7062), abs=1e-3
    )
    assert row["sign_agrees"] is False
    assert rows.loc[("fast", "distance_m"), "pairs"] == 0
    display = tables["published_soft_report"].display
    assert (
        display.loc[
            ("slow", "Distance (m, per traversal)"), "ours soft_report - rigid [95 % CI] (pairs)"
        ]
        == "4 [-8.71, 16.7] (2)"
    )


def test_cli_published_prints_the_comparison_and_says_the_traversals_are_short(
    hand_db, tmp_path, capsys
):
    out = tmp_path / "out"
    assert main(["--db", hand_db[0], "--out", str(out), "--published"]) == 0
    printed = capsys.readouterr().out
    assert "7 of 13 differences agree in sign" in printed
    # Fixture traversals last 12 x 0.02 = 0.24 s, not the publication's 50 s and 25 s.
    assert "Scenario 'slow': our traversals last 0.24 s, the publication's 50 s" in printed
    assert sorted(p.name for p in out.iterdir()) == [
        "published_soft.md",
        "published_soft_report.md",
    ]


def test_cli_published_without_a_rigid_record_has_nothing_to_report(hand_db, tmp_path, capsys):
    assert (
        main(
            [
                "--db",
                hand_db[0],
                "--out",
                str(tmp_path),
                "--published",
                "--where",
                "contact = 'soft'",
            ]
        )
        == 1
    )
    assert "--published needs rollouts of rigid" in capsys.readouterr().err
