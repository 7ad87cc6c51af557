"""Our rigid-vs-soft differences beside the publication's (``lunarexp-report --published``).

Per scenario the publication prints, for its rigid and its soft contact, seven metrics
(:data:`lunarexp.report.published.PUBLISHED_METRICS`). Each is compared with the lunarexp
metric that reads the same quantity (:data:`COMPARABLE_METRICS`): torque and loss per
joint, mechanical and total power per robot, and the loss, total power and total energy
*without* the drives' constant electronics draw P_elec (the publication's mean loss,
0.474 W, is below P_elec = 0.748 W, which every loss sample of the drive model includes,
so its tables leave P_elec out). Ours are the traversal tables' pooled means; our
difference (soft - rigid) is the mean of the paired per-traversal differences with its
paired t interval: traversals with the same scenario, seed and index share command, start
pose and terrain (several runs of one contact and seed are averaged per traversal first).
A sign agrees when ours and the publication's have the same sign; a published difference
of exactly 0 (as printed) has no sign and is not counted.
"""

from __future__ import annotations

import re

import numpy as np
import pandas as pd

from lunarexp.report.published import PUBLISHED_SCENARIOS, PUBLISHED_TRAVERSALS
from lunarexp.report.queries import SAMPLE_METRICS
from lunarexp.report.tables.common import REFERENCE_CONTACT, ReportTable, fmt, scenario_order
from lunarexp.report.tables.stats import paired_interval
from lunarexp.report.tables.traversal import METRIC_LABELS, without_electronics

COMPARABLE_METRICS = {
    "abs_torque": "abs_torque",
    "mech_power": "mech_power",
    "power_loss": "power_loss_no_elec",
    "total_power": "total_power_no_elec",
    "distance_m": "distance_m",
    "total_energy_j": "total_energy_no_elec_j",
    "mcot": "mcot",
}
"""Published metric -> the lunarexp metric (:data:`METRIC_LABELS` key) it is compared with."""

PUBLISHED_SOFT = "soft"
"""The publication's granular contact, compared with each of our non-rigid contacts."""

_PAIR_KEYS = ["scenario", "seed", "traversal_index"]


def per_traversal_values(rollouts: pd.DataFrame, power_partials: pd.DataFrame) -> pd.DataFrame:
    """One row per rollout: contact, pairing keys, ``duration_s`` and each
    :data:`COMPARABLE_METRICS` value of that traversal (sample metrics: the mean over its
    samples; NaN without samples)."""
    rollouts, partials = without_electronics(rollouts, power_partials)
    means = pd.DataFrame({"rollout_id": partials["rollout_id"]})
    for metric in (*SAMPLE_METRICS, "power_loss_no_elec", "total_power_no_elec"):
        with np.errstate(invalid="ignore", divide="ignore"):
            means[metric] = partials[f"{metric}_s"] / partials[f"{metric}_n"]
    ours = list(COMPARABLE_METRICS.values())
    merged = rollouts.merge(means, on="rollout_id", how="left")
    # Float even when no rollout has samples (all NaN), so every metric is numeric.
    merged[ours] = merged[ours].astype(float)
    return merged[["rollout_id", "contact", *_PAIR_KEYS, "duration_s", *ours]]


def _sign_agrees(published_diff: float, interval) -> bool | None:
    if interval is None or published_diff == 0.0:
        return None
    return bool(np.sign(interval.diff) == np.sign(published_diff))


def published_table(
    stats: pd.DataFrame, values: pd.DataFrame, contact: str, level: float = 0.95
) -> ReportTable:
    """Per scenario of the publication that the record has and per published metric: the
    publication's rigid and soft means and their difference, our rigid and ``contact``
    means (``stats``: :func:`lunarexp.report.tables.traversal_stats`), our paired
    difference with its ``level`` interval (``values``: :func:`per_traversal_values`) and
    whether the signs agree; a note "k of n differences agree in sign"."""
    pct = f"{level * 100:g} %"
    diff_key = f"ours {contact} - {REFERENCE_CONTACT} [{pct} CI] (pairs)"
    rows, records = [], []
    scenarios = [s for s in scenario_order(values["scenario"]) if s in PUBLISHED_SCENARIOS]
    for scenario in scenarios:
        mean_per_pair = (
            values[values["scenario"] == scenario]
            .groupby(["contact", *_PAIR_KEYS])
            .mean(numeric_only=True)
        )
        for published_key, ours_key in COMPARABLE_METRICS.items():
            pub_rigid = PUBLISHED_TRAVERSALS[(scenario, REFERENCE_CONTACT)][published_key].mean
            pub_soft = PUBLISHED_TRAVERSALS[(scenario, PUBLISHED_SOFT)][published_key].mean
            ours_mean = {
                c: _pooled_mean(stats, scenario, c, ours_key) for c in (REFERENCE_CONTACT, contact)
            }
            paired = _paired_columns(mean_per_pair, ours_key, contact)
            interval = (
                paired_interval(paired[contact], paired[REFERENCE_CONTACT], level)
                if paired is not None
                else None
            )
            agrees = _sign_agrees(pub_soft - pub_rigid, interval)
            rows.append(
                {
                    "Scenario": scenario,
                    "Metric": METRIC_LABELS[ours_key],
                    "published rigid": fmt(pub_rigid),
                    "published soft": fmt(pub_soft),
                    "published soft - rigid": fmt(pub_soft - pub_rigid),
                    f"ours {REFERENCE_CONTACT}": fmt(ours_mean[REFERENCE_CONTACT]),
                    f"ours {contact}": fmt(ours_mean[contact]),
                    diff_key: (
                        "n/a"
                        if interval is None
                        else f"{fmt(interval.diff)} [{fmt(interval.low)}, {fmt(interval.high)}] "
                        f"({int(interval.df) + 1})"
                    ),
                    "sign agrees": {None: "n/a", True: "yes", False: "no"}[agrees],
                }
            )
            records.append(
                {
                    "scenario": scenario,
                    "metric": published_key,
                    "lunarexp_metric": ours_key,
                    "contact": contact,
                    "published_rigid": pub_rigid,
                    "published_soft": pub_soft,
                    "ours_rigid": ours_mean[REFERENCE_CONTACT],
                    "ours_soft": ours_mean[contact],
                    "diff": np.nan if interval is None else interval.diff,
                    "ci_low": np.nan if interval is None else interval.low,
                    "ci_high": np.nan if interval is None else interval.high,
                    "pairs": 0 if interval is None else int(interval.df) + 1,
                    "sign_agrees": agrees,
                }
            )
    data = pd.DataFrame.from_records(records)
    display = pd.DataFrame.from_records(rows)
    if len(display):
        display = display.set_index(["Scenario", "Metric"])
    return ReportTable(
        name=f"published_{re.sub(r'[^A-Za-z0-9]+', '_', contact).strip('_')}",
        title=f"Beside the published tables: ours {contact} - {REFERENCE_CONTACT} against the "
        f"publication's soft - rigid, per scenario and metric (torque and loss per joint, "
        f"powers per robot, loss, total power and energy without P_elec)",
        display=display,
        data=data,
        notes=[_summary(data, level), *_duration_notes(values, scenarios)],
    )


def _pooled_mean(stats: pd.DataFrame, scenario: str, contact: str, metric: str) -> float:
    cell = stats[
        (stats["scenario"] == scenario)
        & (stats["contact"] == contact)
        & (stats["metric"] == metric)
    ]
    return float(cell["mean"].iloc[0]) if len(cell) else np.nan


def _paired_columns(mean_per_pair: pd.DataFrame, metric: str, contact: str) -> pd.DataFrame | None:
    """The two contacts' per-traversal values side by side, one row per traversal both have."""
    have = mean_per_pair.index.get_level_values("contact")
    if REFERENCE_CONTACT not in have or contact not in have:
        return None
    wide = mean_per_pair[metric].unstack("contact")
    return wide[[REFERENCE_CONTACT, contact]].dropna()


def _summary(data: pd.DataFrame, level: float) -> str:
    if data.empty:
        return "0 of 0 differences agree in sign (no scenario of the publication in the record)."
    counted = data[data["sign_agrees"].notna()]
    agree = counted[counted["sign_agrees"].astype(bool)]
    resolved = agree[(agree["ci_low"] > 0) | (agree["ci_high"] < 0)]
    skipped = len(data) - len(counted)
    return (
        f"{len(agree)} of {len(counted)} differences agree in sign "
        f"({len(resolved)} of them with a {level * 100:g} % interval that excludes 0)"
        + (f"; {skipped} not counted (no pairs, or a published difference of 0)" if skipped else "")
        + "."
    )


def _duration_notes(values: pd.DataFrame, scenarios: list[str]) -> list[str]:
    """A note per scenario whose traversals are not as long as the publication's (within
    5 %): distance and energy grow with the length, so only their signs compare."""
    notes = []
    for scenario in scenarios:
        published_s = PUBLISHED_SCENARIOS[scenario].duration_s
        ours_s = float(values.loc[values["scenario"] == scenario, "duration_s"].max())
        if not abs(ours_s - published_s) <= 0.05 * published_s:
            notes.append(
                f"Scenario '{scenario}': our traversals last {fmt(ours_s)} s, the "
                f"publication's {published_s:g} s; distance and total energy grow "
                "with the length, so only their signs compare."
            )
    return notes
