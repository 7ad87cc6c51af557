"""The effects' arithmetic on hand-made cell values, and the report's signs against its
printed tables."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from lunarexp.report.published import PUBLISHED_TRAVERSALS
from lunarexp.study.claims import REPORT_SIGNS, report_sign
from lunarexp.study.effects import METRICS, Contrast, agreement, cell_values, compute_effects

# Student t quantiles t_{0.975, df} in closed form. df = 1 is the Cauchy law, F(t) = 1/2 +
# atan(t) / pi, so t = tan(0.475 pi) = 12.7062; df = 2 has F(t) = 1/2 + t / (2 sqrt(t^2 + 2)),
# so t / sqrt(t^2 + 2) = 0.95 and t = 0.95 sqrt(2 / (1 - 0.95^2)) = 4.30265 (the tables'
# 12.706 and 4.303).
T_975 = {1: math.tan(0.475 * math.pi), 2: 0.95 * math.sqrt(2 / (1 - 0.95**2))}


def _values(cells: dict[tuple[str, str], list[float]], metric="mcot", speed="slow"):
    """Long cell values: ``{(arm, ground): [value per seed 10, 11, ...]}``."""
    rows = [
        {
            "arm": arm,
            "ground": ground,
            "seed": 10 + i,
            "speed": speed,
            "metric": metric,
            "value": v,
            "traversals": 20,
        }
        for (arm, ground), values in cells.items()
        for i, v in enumerate(values)
    ]
    return pd.DataFrame(rows)


GROUND = Contrast("ground", "S", "soft", ("S", "soft"), ("S", "rigid"), True)
BUDGET = Contrast("budget", "R_plus vs R", "rigid", ("R_plus", "rigid"), ("R", "rigid"), False)


def test_the_estimate_is_the_mean_of_the_per_seed_differences_with_a_t_interval():
    values = _values({("S", "soft"): [0.50, 0.57, 0.49], ("S", "rigid"): [0.40, 0.45, 0.41]})
    effects, by_seed = compute_effects(values, [GROUND], ["slow"])
    row = effects[effects["metric"] == "mcot"].iloc[0]
    seeds = by_seed[by_seed["metric"] == "mcot"]
    # per-seed differences 0.10, 0.12, 0.08: mean 0.10, sd 0.02 (n - 1 denominator), so
    # 0.10 +- 4.30265 x 0.02 / sqrt(3) = [0.0503, 0.1497]
    assert seeds["value"].tolist() == pytest.approx([0.10, 0.12, 0.08])
    assert seeds["seed"].tolist() == [10, 11, 12]
    d = np.array([0.10, 0.12, 0.08])
    half = T_975[2] * d.std(ddof=1) / math.sqrt(3)
    assert row["estimate"] == pytest.approx(d.mean()) == pytest.approx(seeds["value"].mean())
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((0.10 - half, 0.10 + half), rel=1e-6)
    assert half == pytest.approx(0.0497, abs=1e-4)
    assert row["n_seeds"] == 3
    # MCOT: the report finds it lower on soil (C11), so a resolved rise disagrees
    assert (row["report_sign"], row["agrees"]) == ("-", "no")


def test_an_interval_that_contains_zero_is_unresolved_and_an_unsigned_effect_says_so():
    values = _values({("R_plus", "rigid"): [1.0, 2.0], ("R", "rigid"): [1.5, 1.0]})
    effects, _ = compute_effects(values, [BUDGET], ["slow"])
    row = effects[effects["metric"] == "mcot"].iloc[0]
    # differences -0.5, 1.0: mean 0.25 +- 12.706 x 1.0607 / sqrt(2), which contains 0
    half = T_975[1] * np.std([-0.5, 1.0], ddof=1) / math.sqrt(2)
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((0.25 - half, 0.25 + half), rel=1e-6)
    assert (row["report_sign"], row["agrees"]) == ("", "unresolved")
    assert agreement(0.1, 0.3, 0.2, "") == "no claim"
    assert agreement(0.1, 0.3, 0.2, "+") == "yes"
    assert agreement(-0.3, -0.1, -0.2, "+") == "no"
    assert agreement(math.nan, math.nan, 0.2, "+") == "unresolved"


def test_every_effect_row_is_there_while_cells_are_missing():
    values = _values({("S", "soft"): [0.5, 0.6, 0.4], ("S", "rigid"): [0.4]})
    effects, by_seed = compute_effects(values, [GROUND, BUDGET], ["slow", "fast"])
    assert len(effects) == 2 * 2 * len(METRICS)
    mcot = effects[(effects["metric"] == "mcot") & (effects["speed"] == "slow")]
    ground, budget = mcot.iloc[0], mcot.iloc[1]
    # one seed on both sides: an estimate, no interval
    assert ground["n_seeds"] == 1 and ground["estimate"] == pytest.approx(0.1)
    assert math.isnan(ground["ci_low"]) and ground["agrees"] == "unresolved"
    assert budget["n_seeds"] == 0 and math.isnan(budget["estimate"])
    assert len(by_seed) == 1


def test_cell_values_are_each_policys_mean_over_its_traversals():
    cells = pd.DataFrame(
        {"arm": ["S", "S"], "seed": [10, 10], "ground": ["soft", "rigid"], "evaluation_id": [7, 8]}
    )
    metrics = pd.DataFrame(
        {
            "rollout_id": [1, 2, 3],
            "evaluation_id": [7, 7, 8],
            "scenario": ["slow"] * 3,
            **{m: [1.0, 2.0, 5.0] for m in METRICS},
        }
    )
    values = cell_values(cells, metrics)
    soft = values[(values["ground"] == "soft") & (values["metric"] == "mcot")].iloc[0]
    assert (soft["value"], soft["traversals"], soft["speed"]) == (1.5, 2, "slow")


# The study's metric -> (published metric, statistic) it is signed from.
PUBLISHED = {
    "abs_torque": ("abs_torque", "mean"),
    "abs_torque_max": ("abs_torque", "max"),
    "mech_power": ("mech_power", "mean"),
    "mech_power_max": ("mech_power", "max"),
    "power_loss_no_elec": ("power_loss", "mean"),
    "power_loss_no_elec_max": ("power_loss", "max"),
    "total_power_no_elec": ("total_power", "mean"),
    "total_power_no_elec_max": ("total_power", "max"),
    "distance_m": ("distance_m", "mean"),
    "total_energy_no_elec_j": ("total_energy_j", "mean"),
    "mcot": ("mcot", "mean"),
}


@pytest.mark.parametrize("metric", sorted(PUBLISHED))
def test_the_report_signs_are_those_of_its_printed_tables(metric):
    name, stat = PUBLISHED[metric]
    for speed in ("slow", "fast"):
        soil = getattr(PUBLISHED_TRAVERSALS[(speed, "soft")][name], stat)
        rigid = getattr(PUBLISHED_TRAVERSALS[(speed, "rigid")][name], stat)
        expected = None if soil == rigid else (1 if soil > rigid else -1)
        assert report_sign(metric, speed) == expected, (metric, speed)


def test_every_metric_has_a_report_sign_entry():
    assert set(REPORT_SIGNS) == set(METRICS)
    assert (report_sign("duty_factor", "slow"), report_sign("stride_length_m", "fast")) == (1, -1)
