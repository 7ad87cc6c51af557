"""The across-seeds table: each run's mean over its traversals, then mean ± sd over runs.

Per scenario and metric, every contact model's across-run mean ± sd (n seeds), and the
reference contact minus each other contact with a Welch t interval over the per-run
means (:func:`lunarexp.report.tables.stats.welch_interval`); per-robot powers of a run
are pooled over all its steps.
"""

from __future__ import annotations

import math

import pandas as pd

from lunarexp.report.tables.common import (
    REFERENCE_CONTACT,
    ReportTable,
    contact_order,
    fmt,
    scenario_order,
)
from lunarexp.report.tables.stats import welch_interval

SEED_METRICS = {
    "distance_m": "Distance (m, per traversal)",
    "total_energy_j": "Total energy (J, per traversal)",
    "mcot": "MCOT (-, per traversal)",
    "tracking_error": "Tracking error (-, per traversal)",
    "mech_power": "Mean mechanical power (W, per robot)",
    "total_power": "Mean total power (W, per robot)",
}


def per_run_means(rollouts: pd.DataFrame, power_partials: pd.DataFrame) -> pd.DataFrame:
    """One row per run and scenario: mean over its traversals of the per-traversal
    metrics, and its per-robot mean powers pooled over all its steps."""
    by = ["contact", "scenario", "run_id", "seed"]
    traversal = rollouts.groupby(by)[[m for m in SEED_METRICS if m in rollouts]].mean()
    merged = rollouts[["rollout_id", *by]].merge(power_partials, on="rollout_id")
    sums = merged.groupby(by)[
        ["mech_power_s", "mech_power_n", "total_power_s", "total_power_n"]
    ].sum()
    power = pd.DataFrame(
        {
            "mech_power": sums["mech_power_s"] / sums["mech_power_n"],
            "total_power": sums["total_power_s"] / sums["total_power_n"],
        }
    )
    return traversal.join(power, how="left").reset_index()


def seeds_table(runs: pd.DataFrame, level: float = 0.95) -> ReportTable:
    """Per scenario and metric: across-run mean ± sd (n seeds) per contact, and the
    reference contact minus each other contact with a Welch t interval."""
    contacts = contact_order(runs["contact"])
    others = (
        [c for c in contacts if c != REFERENCE_CONTACT] if REFERENCE_CONTACT in contacts else []
    )
    pct = f"{level * 100:g} %"
    rows, records = [], []
    for scenario in scenario_order(runs["scenario"]):
        sub = runs[runs["scenario"] == scenario]
        for metric, label in SEED_METRICS.items():
            row = {"Scenario": scenario, "Metric": label}
            values = {
                c: sub.loc[sub["contact"] == c, metric].dropna().to_numpy(float) for c in contacts
            }
            for c in contacts:
                v = values[c]
                sd = v.std(ddof=1) if len(v) > 1 else math.nan
                mean = v.mean() if len(v) else math.nan
                row[f"{c} mean ± sd (n seeds)"] = f"{fmt(mean)} ± {fmt(sd)} ({len(v)})"
                records.append(
                    {
                        "scenario": scenario,
                        "metric": metric,
                        "contact": c,
                        "n_seeds": len(v),
                        "mean": mean,
                        "sd": sd,
                    }
                )
            for c in others:
                interval = welch_interval(values[REFERENCE_CONTACT], values[c], level)
                key = f"{REFERENCE_CONTACT} - {c} [{pct} CI]"
                if interval is None:
                    fewest = min(len(values[REFERENCE_CONTACT]), len(values[c]))
                    row[key] = f"n/a ({fewest} seed{'' if fewest == 1 else 's'})"
                    continue
                row[key] = f"{fmt(interval.diff)} [{fmt(interval.low)}, {fmt(interval.high)}]"
                records.append(
                    {
                        "scenario": scenario,
                        "metric": metric,
                        "contact": f"{REFERENCE_CONTACT} - {c}",
                        "diff": interval.diff,
                        "ci_low": interval.low,
                        "ci_high": interval.high,
                        "welch_df": interval.df,
                    }
                )
            rows.append(row)
    display = pd.DataFrame(rows).set_index(["Scenario", "Metric"])
    return ReportTable(
        name="seeds",
        title=f"Across seeds: each run's mean over its traversals, then mean ± sd over runs "
        f"(n seeds); difference {REFERENCE_CONTACT} - other with a {pct} Welch t interval "
        "over the per-run means",
        display=display,
        data=pd.DataFrame(records),
    )
