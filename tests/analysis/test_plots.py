"""Report figures (lunarexp.analysis.plots) render to PNG without a display and carry the
report's styling."""

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.image import imread

from lunarexp.analysis.plots import (
    plot_distributions,
    plot_footfall,
    plot_joint_torques,
    plot_power,
)

DT = 0.02
T_S = np.arange(250) * DT
KINDS = ["yaw", "pitch", "knee"] * 4
NAMES = [f"{leg}_{kind}" for leg in ("fl", "fr", "rl", "rr") for kind in ("yaw", "pitch", "knee")]


def assert_png_has_content(path):
    # Compare with a blank canvas of the same pixel size: drawn lines, bars and text make
    # the PNG compress far worse than plain white, and leave many non-white pixels.
    pixels = imread(path)[..., :3]
    height, width = pixels.shape[:2]
    blank_path = path.with_name("blank_" + path.name)
    Figure(figsize=(width / 100, height / 100)).savefig(blank_path, format="png", dpi=100)
    assert imread(blank_path).shape[:2] == (height, width)
    assert path.stat().st_size > 2 * blank_path.stat().st_size
    assert pixels.std() > 0.05
    assert (pixels.min(axis=-1) < 0.9).mean() > 0.01


def test_joint_torques_png_and_kind_colours(tmp_path):
    torque = np.sin(2 * np.pi * 2 * T_S[:, None] + np.arange(12)) * (1 + np.arange(12) % 3)
    out = tmp_path / "torques.png"
    fig = plot_joint_torques(T_S, torque, KINDS, NAMES, png_path=out)
    assert_png_has_content(out)
    ax = fig.axes[0]
    colours = {line.get_label(): to_rgba(line.get_color()) for line in ax.lines}
    assert colours["fl_yaw"] == to_rgba("tab:red")
    assert colours["rr_pitch"] == to_rgba("tab:blue")
    assert colours["rl_knee"] == to_rgba("tab:green")
    assert "N m" in ax.get_ylabel() and "(s)" in ax.get_xlabel()


def test_joint_torques_rejects_unknown_kind():
    with pytest.raises(ValueError, match="kind"):
        plot_joint_torques(T_S, np.zeros((250, 12)), ["hip"] * 12)


def test_power_png_colours_and_per_robot_label(tmp_path):
    mech = 2.27 * (1 + np.sin(2 * np.pi * T_S))
    total = mech + 12 * 0.474
    out = tmp_path / "power.png"
    fig = plot_power(T_S, mech, total, png_path=out)
    assert_png_has_content(out)
    ax = fig.axes[0]
    by_label = {line.get_label(): to_rgba(line.get_color()) for line in ax.lines}
    assert by_label == {"mechanical": to_rgba("tab:blue"), "total": to_rgba("tab:red")}
    assert "per robot (sum of 12 joints)" in ax.get_legend().get_title().get_text()


def test_footfall_draws_one_bar_per_stance(tmp_path):
    contact = np.zeros((250, 4), dtype=bool)
    for f, shift in enumerate([0, 12, 12, 0]):
        for start in range(shift, 250, 25):
            contact[start : start + 15, f] = True
    out = tmp_path / "footfall.png"
    fig = plot_footfall(T_S, contact, png_path=out)
    assert_png_has_content(out)
    ax = fig.axes[0]
    # 10 stance runs per foot (fl, rr start at 0; fr, rl at 12, the last one cut at 250).
    assert [len(coll.get_paths()) for coll in ax.collections] == [10, 10, 10, 10]
    assert [tick.get_text() for tick in ax.get_yticklabels()] == ["rr", "rl", "fr", "fl"]


def test_distributions_by_contact_model(tmp_path):
    rng = np.random.default_rng(0)
    df = pd.DataFrame(
        {
            "contact": ["rigid"] * 100 + ["soft"] * 100,
            "mcot": np.concatenate(
                [rng.normal(0.485, 0.0256, 100), rng.normal(0.475, 0.0209, 100)]
            ),
        }
    )
    df.loc[3, "mcot"] = np.nan
    out = tmp_path / "mcot.png"
    fig = plot_distributions(df, "mcot", by="contact", png_path=out)
    assert_png_has_content(out)
    legend = [text.get_text() for text in fig.axes[0].get_legend().get_texts()]
    assert legend == ["rigid (n=99)", "soft (n=100)"]
    with pytest.raises(ValueError, match="lacks"):
        plot_distributions(df, "distance_m")
