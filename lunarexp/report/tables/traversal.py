"""Traversal tables: per scenario, each metric's mean ± sd and max for each contact model.

Sample metrics (torque, power) are pooled over all joint samples or steps of a group,
per-traversal metrics over its traversals (outcome flags: mean = fraction of
traversals); moments come from the queries' partial sums (:mod:`.stats`). Rows "without
P_elec" subtract the drives' constant electronics draw (DT50M: 0.748 W per joint, in
every stored loss) from the loss, total power and total energy: the report's tables
leave it out, the physical totals include it. Row labels (:data:`METRIC_LABELS`) give
each metric's unit and whether a value is per joint, per robot or per traversal.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from lunarexp.analysis.power import DT50M
from lunarexp.report.queries import OUTCOME_FLAGS, SAMPLE_METRICS, TRAVERSAL_COLUMNS
from lunarexp.report.tables.common import ReportTable, contact_order, fmt
from lunarexp.report.tables.stats import stats_from_sums

METRIC_LABELS = {
    "abs_torque": "Absolute joint torque (Nm, per joint)",
    "mech_power": "Mechanical power (W, per robot)",
    "power_loss": "Power loss (W, per joint)",
    "power_loss_no_elec": "Power loss without P_elec (W, per joint)",
    "total_power": "Total power (W, per robot)",
    "total_power_no_elec": "Total power without P_elec (W, per robot)",
    "distance_m": "Distance (m, per traversal)",
    "total_energy_j": "Total energy (J, per traversal)",
    "total_energy_no_elec_j": "Total energy without P_elec (J, per traversal)",
    "mcot": "MCOT (-, per traversal)",
    "tracking_error": "Tracking error (-, per traversal)",
    "net_tracking_error": "Net tracking error (-, per traversal)",
    "bottomed_fraction": "Bottomed (fraction of foot samples on the ground under the soil, "
    "per traversal)",
    "fell": "Fell (fraction of traversals)",
    "diverged": "Diverged (fraction of traversals)",
}
"""Row labels of the traversal tables: unit and what one value is (docs/conventions.md,
"Power-table semantics")."""


def _combine(frame: pd.DataFrame, prefix: str, by: list[str]) -> pd.DataFrame:
    """Add up the partials ``prefix_n/_s/_ss`` and take the max of ``prefix_max`` per group."""
    cols = [f"{prefix}_{k}" for k in ("n", "s", "ss", "max")]
    grouped = frame.groupby(by, sort=True)[cols]
    agg = grouped.agg(
        {cols[0]: "sum", cols[1]: "sum", cols[2]: "sum", cols[3]: "max"}
    ).reset_index()
    mean, sd = stats_from_sums(agg[cols[0]], agg[cols[1]], agg[cols[2]])
    return pd.DataFrame(
        {
            **{k: agg[k] for k in by},
            "metric": prefix,
            "n": agg[cols[0]].astype("int64"),
            "mean": mean,
            "sd": sd,
            "max": agg[cols[3]].astype(float),
        }
    )


def _shifted(frame: pd.DataFrame, prefix: str, new_prefix: str, shift) -> pd.DataFrame:
    """Partials ``new_prefix_n/_s/_ss/_max`` of the values of ``prefix`` minus ``shift``
    (a scalar or one value per row): sum(x - c) = s - n c, sum((x - c)^2) = ss - 2 c s + n c^2."""
    n, s, ss, mx = (frame[f"{prefix}_{k}"].astype(float) for k in ("n", "s", "ss", "max"))
    return pd.DataFrame(
        {
            f"{new_prefix}_n": frame[f"{prefix}_n"],
            f"{new_prefix}_s": s - n * shift,
            f"{new_prefix}_ss": ss - 2 * shift * s + n * shift**2,
            f"{new_prefix}_max": mx - shift,
        },
        index=frame.index,
    )


def without_electronics(
    rollouts: pd.DataFrame, power_partials: pd.DataFrame, p_elec_w: float = DT50M.p_elec_w
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The loss, total power and total energy without the drives' constant draw.

    Returns ``rollouts`` with ``total_energy_no_elec_j`` = total_energy_j - p_elec_w x its
    joint samples x dt_s (the rectangle rule the energy was integrated with; NaN for a
    rollout without joint samples), and ``power_partials`` with ``power_loss_no_elec_*``
    (each joint sample less ``p_elec_w``) and ``total_power_no_elec_*`` (each step less
    ``p_elec_w`` x the joints recorded per step, power_loss_n / total_power_n: every
    lunarexp step records all of them).
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        joints_per_step = power_partials["power_loss_n"] / power_partials["total_power_n"]
    partials = pd.concat(
        [
            power_partials,
            _shifted(power_partials, "power_loss", "power_loss_no_elec", p_elec_w),
            _shifted(
                power_partials, "total_power", "total_power_no_elec", p_elec_w * joints_per_step
            ),
        ],
        axis=1,
    )
    joint_samples = rollouts[["rollout_id"]].merge(
        power_partials[["rollout_id", "power_loss_n"]], on="rollout_id", how="left"
    )["power_loss_n"]
    energy = (
        rollouts["total_energy_j"].astype(float).to_numpy()
        - p_elec_w * joint_samples.to_numpy(float) * rollouts["dt_s"].astype(float).to_numpy()
    )
    return rollouts.assign(total_energy_no_elec_j=energy), partials


def _traversal_moments(rollouts: pd.DataFrame, column: str, by: list[str]) -> pd.DataFrame:
    """Per group of ``by``, the partials ``column_n/_s/_ss/_max`` of a per-traversal column."""
    values = rollouts[[*by, column]].dropna().assign(_square=lambda f: f[column] ** 2)
    agg = (
        values.groupby(by)
        .agg(n=(column, "count"), s=(column, "sum"), ss=("_square", "sum"), max=(column, "max"))
        .reset_index()
    )
    return agg.rename(columns={k: f"{column}_{k}" for k in ("n", "s", "ss", "max")})


def traversal_stats(
    traversal_partials: pd.DataFrame, rollouts: pd.DataFrame, power_partials: pd.DataFrame
) -> pd.DataFrame:
    """Long table (contact, scenario, metric, n, mean, sd, max) of every traversal-table
    metric: sample metrics pooled over all samples of the group, traversal metrics over
    its traversals (outcome flags ``fell``, ``diverged``: mean = fraction of traversals),
    and the loss, total power and total energy without P_elec (:func:`without_electronics`)."""
    by = ["contact", "scenario"]
    rollouts, power_partials = without_electronics(rollouts, power_partials)
    samples = power_partials.merge(rollouts[["rollout_id", *by]], on="rollout_id")
    parts = [
        _combine(samples, m, by)
        for m in (*SAMPLE_METRICS, "power_loss_no_elec", "total_power_no_elec")
    ]
    parts += [_combine(traversal_partials, m, by) for m in (*TRAVERSAL_COLUMNS, *OUTCOME_FLAGS)]
    parts.append(
        _combine(
            _traversal_moments(rollouts, "total_energy_no_elec_j", by), "total_energy_no_elec_j", by
        )
    )
    out = pd.concat(parts, ignore_index=True)
    rank = list(METRIC_LABELS).index
    return out.sort_values(
        ["scenario", "contact", "metric"],
        key=lambda c: c.map(rank) if c.name == "metric" else c,
        ignore_index=True,
    )


def traversal_table(stats: pd.DataFrame, scenario: str, traversals: pd.DataFrame) -> ReportTable:
    """Rows = metrics, columns = contact model x (mean ± sd, max), for one scenario."""
    data = stats[stats["scenario"] == scenario]
    contacts = contact_order(data["contact"])
    counts = traversals[traversals["scenario"] == scenario].set_index("contact")["traversals"]
    rows = {}
    for metric, label in METRIC_LABELS.items():
        row = {}
        for contact in contacts:
            cell = data[(data["contact"] == contact) & (data["metric"] == metric)]
            if cell.empty:
                row[f"{contact} mean ± sd"], row[f"{contact} max"] = "n/a", "n/a"
                continue
            c = cell.iloc[0]
            if metric in OUTCOME_FLAGS:  # n = 0: no traversal recorded the flag (pre-v3)
                count = int(round(c["mean"] * c["n"])) if c["n"] else 0
                row[f"{contact} mean ± sd"] = (
                    f"{fmt(c['mean'])} ({count}/{c['n']})" if c["n"] else "n/a"
                )
                row[f"{contact} max"] = ""
            else:
                row[f"{contact} mean ± sd"] = f"{fmt(c['mean'])} ± {fmt(c['sd'])}"
                row[f"{contact} max"] = fmt(c["max"])
        rows[label] = row
    rows["Traversals (n)"] = {
        **{f"{c} mean ± sd": str(int(counts.get(c, 0))) for c in contacts},
        **{f"{c} max": "" for c in contacts},
    }
    display = pd.DataFrame.from_dict(rows, orient="index")
    display = display[[f"{c} {k}" for c in contacts for k in ("mean ± sd", "max")]]
    display.index.name = "Metric"
    n_text = ", ".join(f"{c}: {int(counts.get(c, 0))}" for c in contacts)
    return ReportTable(
        name=f"traversal_{scenario}",
        title=f"Traversal statistics, scenario '{scenario}' ({n_text} traversals): "
        "mean ± sd and max; per joint = pooled over joints and steps, per robot = "
        "sum over the joints at each step, pooled over steps",
        display=display,
        data=data.reset_index(drop=True),
    )
