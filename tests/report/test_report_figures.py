"""Report figures: rigid and soft side by side per leg, footfall stacks, overlaid
distributions with published means, training curves, and what their captions say."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgba

from lunarexp.analysis.plots import (
    CONTACT_COLORS,
    plot_footfall_stack,
    plot_joints_by_leg,
    plot_metric_overlay,
    plot_training_curves,
)
from lunarexp.report import build_report
from lunarexp.report.figures import paired_traversals, report_figures
from lunarexp.report.published import PUBLISHED_TRAVERSALS, published_means
from lunarexp.report.runs import run_listing, training_curves

T_S = np.arange(200) * 0.02
NAMES = [f"{leg}_{kind}" for leg in ("fl", "rl", "rr", "fr") for kind in ("yaw", "pitch", "knee")]


def test_joints_by_leg_one_row_per_leg_columns_on_shared_axes():
    rigid = np.sin(2 * np.pi * T_S[:, None] + np.arange(12))
    soft = 3.0 * rigid
    fig = plot_joints_by_leg({"rigid": (T_S, rigid), "soft": (T_S, soft)}, NAMES, "torque (N m)")
    axes = np.array(fig.axes[:8]).reshape(4, 2)
    assert [ax.get_title() for ax in axes[0]] == ["rigid", "soft"]
    assert [ax.get_ylabel() for ax in axes[:, 0]] == [
        f"{leg}: torque (N m)" for leg in ("fl", "rl", "rr", "fr")
    ]
    # The soft panels reach 3 N m: every panel, rigid ones included, shows that range.
    assert {ax.get_ylim() for ax in axes.flat} == {axes[0, 1].get_ylim()}
    assert axes[0, 1].get_ylim()[1] >= 3.0
    colours = [to_rgba(line.get_color()) for line in axes[1, 0].lines]
    assert colours == [to_rgba("tab:red"), to_rgba("tab:blue"), to_rgba("tab:green")]


def test_joints_by_leg_rejects_names_without_a_joint_kind():
    with pytest.raises(ValueError, match="kind"):
        plot_joints_by_leg({"rigid": (T_S, np.zeros((200, 1)))}, ["fl_hip"], "torque (N m)")


def test_power_by_leg_has_a_robot_row_in_the_report_colours():
    mech, total = np.ones(200), 2 * np.ones(200)
    fig = plot_joints_by_leg(
        {"rigid": (T_S, np.zeros((200, 12)))},
        NAMES,
        "power (W)",
        robot_power={"rigid": (mech, total)},
    )
    robot = fig.axes[0]
    assert [to_rgba(line.get_color()) for line in robot.lines] == [
        to_rgba("tab:blue"),
        to_rgba("tab:red"),
    ]
    assert robot.get_ylabel() == "robot (W)" and len(fig.axes) == 5


def test_footfall_stack_draws_rigid_above_soft_with_their_titles():
    rigid = np.zeros((200, 4), dtype=bool)
    rigid[::25] = True  # one-sample stances every 0.5 s: 8 per foot
    soft = np.ones((200, 4), dtype=bool)
    fig = plot_footfall_stack(
        {
            "rigid: duty factor 0.04, irregular": (T_S, rigid),
            "soft: duty factor 1.00, standing": (T_S, soft),
        }
    )
    top, bottom = fig.axes
    assert top.get_title(loc="left").startswith("rigid")
    assert bottom.get_title(loc="left").startswith("soft")
    assert [len(c.get_paths()) for c in top.collections] == [8] * 4
    assert [len(c.get_paths()) for c in bottom.collections] == [1] * 4


def test_metric_overlay_marks_published_means_in_their_contact_colour():
    df = pd.DataFrame(
        {"contact": ["rigid"] * 3 + ["soft"] * 3, "mcot": [0.4, 0.5, 0.6, 0.3, 0.35, 0.4]}
    )
    fig = plot_metric_overlay(
        df, {"mcot": "MCOT (-)"}, marks={"mcot": published_means("slow", "mcot")}
    )
    ax = fig.axes[0]
    dashed = {
        line.get_label(): (line.get_xdata()[0], to_rgba(line.get_color()))
        for line in ax.lines
        if line.get_linestyle() == "--"
    }
    # The publication's slow-walk MCOT: 0.485 rigid, 0.475 soft.
    assert dashed == {
        "published rigid 0.485": (0.485, to_rgba(CONTACT_COLORS["rigid"])),
        "published soft 0.475": (0.475, to_rgba(CONTACT_COLORS["soft"])),
    }
    solid = sorted(line.get_xdata()[0] for line in ax.lines if line.get_linestyle() == "-")
    assert solid == pytest.approx([0.35, 0.5])  # the means here


def test_published_tables_hold_both_scenarios_and_terrains():
    assert set(PUBLISHED_TRAVERSALS) == {
        (s, t) for s in ("slow", "fast") for t in ("rigid", "soft")
    }
    assert PUBLISHED_TRAVERSALS[("fast", "soft")]["total_power"].max == 107.0
    assert published_means("slow", "total_energy_j") == {
        "published rigid": 382.0,
        "published soft": 409.0,
    }
    assert published_means("uphill", "mcot") == {}


def test_training_curves_one_column_per_contact_one_line_per_run():
    df = pd.DataFrame(
        {
            "iteration": [1, 2, 1, 2, 2],
            "contact": ["rigid"] * 4 + ["soft"],
            "run_label": ["run 1", "run 1", "run 3", "run 3", "run 2"],
            "mean_reward": [0.0, 1.0, 0.5, 1.5, 2.0],
            "terrain_difficulty": [np.nan] * 5,
        }
    )
    fig = plot_training_curves(df, {"mean_reward": "reward", "terrain_difficulty": "difficulty"})
    rigid, soft = fig.axes  # the all-NaN difficulty row is left out
    assert (rigid.get_title(), soft.get_title()) == ("rigid", "soft")
    assert (len(rigid.lines), len(soft.lines)) == (2, 1)
    assert rigid.get_ylim() == soft.get_ylim()


def test_training_curves_carry_the_action_noise_of_the_iteration_extras(gait_db):
    with gait_db[1].connect() as conn:
        curves = training_curves(conn, [1, 2])
        runs = run_listing(conn, run_ids=[1, 2])
        figure = next(
            f
            for f in report_figures(conn, build_report(gait_db[1]).rollouts, runs)
            if f.name == "training_curves"
        )
    # The fixture's rigid iterations k = 1..20 log action_std 0.5 - 0.01 (k - 1); the soft
    # run's log none.
    rigid = curves[curves["run_id"] == 1]
    assert rigid["action_std"].tolist() == pytest.approx([0.5 - 0.01 * k for k in range(20)])
    assert curves.loc[curves["run_id"] == 2, "action_std"].isna().all()
    # Rows: reward, episode length, terrain difficulty, action noise; columns rigid, soft.
    assert len(figure.figure.axes) == 8
    assert figure.figure.axes[6].get_ylabel() == "action noise std (-)"
    assert "exploration noise" in figure.caption


def test_paired_traversal_avoids_the_fall_and_pairs_seed_and_index(gait_db):
    report = build_report(gait_db[1])
    pairs = paired_traversals(report.rollouts)
    # Slow traversal 0 fell under rigid: slow takes traversal 1, fast its only one.
    assert [(p["scenario"].iloc[0], p["traversal_index"].iloc[0]) for p in pairs] == [
        ("slow", 1),
        ("fast", 0),
    ]
    assert [p["contact"].tolist() for p in pairs] == [["rigid", "soft"]] * 2
    named = report.rollouts.query(
        "contact == 'soft' and scenario == 'slow' and traversal_index == 0"
    )
    pair = paired_traversals(report.rollouts, [int(named["rollout_id"].iloc[0])])
    assert len(pair) == 1 and pair[0]["traversal_index"].tolist() == [0, 0]


def test_report_figures_and_their_captions(gait_db):
    report = build_report(gait_db[1])
    with gait_db[1].connect() as conn:
        runs = run_listing(conn, run_ids=[1, 2])
        figures = {f.name: f for f in report_figures(conn, report.rollouts, runs)}
    assert set(figures) == {
        "torque_slow_seed0_index1",
        "power_slow_seed0_index1",
        "footfall_slow_seed0_index1",
        "torque_fast_seed0_index0",
        "power_fast_seed0_index0",
        "footfall_fast_seed0_index0",
        "distributions_slow",
        "distributions_fast",
        "training_curves",
        "training_reward_terms",
    }
    torque = figures["torque_slow_seed0_index1"].caption
    assert "rigid (run 1), soft (run 2)" in torque and "traversal 1" in torque
    # The fixture's gaits are regular from 2.6 s: the 4 s window starts there (to a sample
    # or two, where each trace's last irregular stance ends), with stride periods of
    # exactly 0.5 s (rigid) and 0.7 s (soft).
    start = float(torque.split("Window ")[1].split("-")[0])
    assert 2.3 < start <= 2.7
    assert "sd of stride period: rigid 0.000 s, soft 0.000 s" in torque
    assert "every 0.02 s (50 Hz)" in torque and "end of each control step" in torque
    footfall = figures["footfall_slow_seed0_index1"]
    titles = [ax.get_title(loc="left") for ax in footfall.figure.axes]
    assert titles[0].startswith("rigid (run 1): duty factor")
    assert titles[1].startswith("soft (run 2)")
    # conftest.GAIT: the soft trot stands 0.8 of each stride (the irregular start a little more).
    assert float(titles[1].split("duty factor ")[1].split(",")[0]) == pytest.approx(0.8, abs=0.03)
    # The fixture's traversals last 10 s, not the published 50 s: only MCOT is marked.
    assert "marked for MCOT only" in figures["distributions_slow"].caption
    assert "run 2 (soft, seed 0, from run 1)" in figures["training_curves"].caption
    png = figures["distributions_fast"].png()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
