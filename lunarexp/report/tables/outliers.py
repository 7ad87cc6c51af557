"""The outlier table: traversals far above their group, with what it takes to replay them.

Outliers follow the robust rule value > median + 3 MAD within (contact, scenario), with
MAD = 1.4826 median |x - median| (the consistent estimate of sd for normal data, as in
Leys et al. 2013, J. Exp. Soc. Psychol. 49:764), so "3 MAD" is a robust "3 sd".

An outlier must also lie at least 5 % above its group's median. A peak that saturates has
almost no spread: the soil policies of the quick preset reach a per-robot peak total power
of 138.8-140 W in every traversal (MAD 0.03 W), and under the bare 3-MAD rule the
traversals peaking a fraction of a watt higher were listed: 35 of the 200 of seed 0's
medium evaluation.
"""

from __future__ import annotations

import pandas as pd

from lunarexp.report.tables.common import ReportTable, fmt

MAD_TO_SD = 1.4826
"""1 / Phi^-1(3/4): scales the median absolute deviation to sd for normal data."""

OUTLIER_MADS = 3.0

OUTLIER_MIN_EXCESS = 0.05
"""The least excess over the median, as a fraction of |median|, that counts as an outlier."""

OUTLIER_METRICS = {
    "total_energy_j": "total energy (J, per traversal)",
    "total_power_max": "peak total power (W, per robot)",
}


def outliers_table(
    rollouts: pd.DataFrame,
    power_partials: pd.DataFrame,
    n_mads: float = OUTLIER_MADS,
    min_excess: float = OUTLIER_MIN_EXCESS,
) -> ReportTable:
    """Traversals with a value > median + max(n_mads x MAD, min_excess x |median|) (MAD
    scaled, see module docstring) of their contact and scenario, with what it takes to
    replay them."""
    keys = ["run_id", "contact", "seed", "scenario", "traversal_index", "eval_seed", "rollout_id"]
    frame = rollouts.merge(
        power_partials[["rollout_id", "total_power_max"]], on="rollout_id", how="left"
    )
    found = []
    for _, grp in frame.groupby(["contact", "scenario"], sort=True):
        for metric in OUTLIER_METRICS:
            values = grp[metric].astype(float)
            median = values.median()
            mad = MAD_TO_SD * (values - median).abs().median()
            threshold = median + max(n_mads * mad, min_excess * abs(median))
            hit = grp[values > threshold]
            for _, row in hit.iterrows():
                found.append(
                    {
                        **{k: row[k] for k in keys},
                        "metric": metric,
                        "value": float(row[metric]),
                        "median": median,
                        "threshold": threshold,
                    }
                )
    data = pd.DataFrame(found, columns=[*keys, "metric", "value", "median", "threshold"])
    display = (
        data.assign(
            metric=data["metric"].map(OUTLIER_METRICS),
            value=data["value"].map(fmt),
            median=data["median"].map(fmt),
            threshold=data["threshold"].map(fmt),
        )
        .rename(columns={"traversal_index": "index"})
        .set_index("run_id")
    )
    title = (
        f"Outliers: traversals with total energy or peak per-robot total power > median + "
        f"{n_mads:g} MAD of their contact and scenario (MAD scaled by {MAD_TO_SD} to "
        f"estimate sd) and at least {min_excess * 100:g} % above that median; replay with the "
        "run's checkpoint, the scenario, index and eval_seed"
    )
    notes = [] if len(data) else ["No outliers."]
    return ReportTable(name="outliers", title=title, display=display, data=data, notes=notes)
