"""Report tables from the query results of :mod:`lunarexp.report.queries` (pure pandas).

Every table is a :class:`ReportTable`: ``data`` holds the numbers (long format, what CSV
gets), ``display`` the formatted table (what markdown and LaTeX get). Statistics:

- mean, sd (n - 1 denominator) and max are combined from partial sums
  ``(n, sum, sum of squares, max)``: sd = sqrt((ss - s^2 / n) / (n - 1));
- the across-seeds difference uses Welch's t interval over per-run means
  (``scipy.stats``); paired rigid/soft traversals get the paired t interval
  (:func:`paired_interval`);
- rows "without P_elec" subtract the drives' constant electronics draw (DT50M: 0.748 W
  per joint, in every stored loss) from the loss, total power and total energy: the
  report's tables leave it out, the physical totals include it;
- outliers follow the robust rule value > median + 3 MAD within (contact, scenario), with
  MAD = 1.4826 median |x - median| (the consistent estimate of sd for normal data, as in
  Leys et al. 2013, J. Exp. Soc. Psychol. 49:764), so "3 MAD" is a robust "3 sd".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import scipy.stats
from tabulate import tabulate

from lunarexp.analysis.gait import StanceRule, gait_summary, stance_from_force
from lunarexp.analysis.power import DT50M
from lunarexp.report.queries import OUTCOME_FLAGS, SAMPLE_METRICS, TRAVERSAL_COLUMNS
from lunarexp.robot.model import LEGS

REFERENCE_CONTACT = "rigid"
"""Contact model listed first and subtracted from in the across-seeds differences."""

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
"""Row labels of the traversal tables: unit and what one value is (docs/conventions.md, "Power-table semantics")."""

SEED_METRICS = {
    "distance_m": "Distance (m, per traversal)",
    "total_energy_j": "Total energy (J, per traversal)",
    "mcot": "MCOT (-, per traversal)",
    "tracking_error": "Tracking error (-, per traversal)",
    "mech_power": "Mean mechanical power (W, per robot)",
    "total_power": "Mean total power (W, per robot)",
}

MAD_TO_SD = 1.4826
"""1 / Phi^-1(3/4): scales the median absolute deviation to sd for normal data."""
OUTLIER_MADS = 3.0

GAIT_COLUMNS = {
    "duty_factor": "Duty factor (-)",
    "stride_length_m": "Stride length (m)",
    "stride_frequency_hz": "Stride frequency (Hz)",
    "swing_height_m": "Swing height (m)",
    "slip_m_s": "Slip (m/s)",
}
FOOT_NAMES = tuple(f"{leg}_foot" for leg in LEGS)


@dataclass
class ReportTable:
    """One table of the report."""

    name: str
    """File stem (``traversal_slow``)."""
    title: str
    display: pd.DataFrame
    """Formatted strings; the index is the first column."""
    data: pd.DataFrame
    """Numbers, long format."""
    notes: list[str] = field(default_factory=list)


def contact_order(contacts: Sequence[str]) -> list[str]:
    """The reference contact first, then the others alphabetically."""
    unique = sorted(set(contacts))
    return sorted(unique, key=lambda c: (c != REFERENCE_CONTACT, c))


def scenario_order(scenarios: Sequence[str]) -> list[str]:
    """The report's order (slow, then fast), then any other scenario alphabetically."""
    unique = set(scenarios)
    return [s for s in ("slow", "fast") if s in unique] + sorted(unique - {"slow", "fast"})


def fmt(x: float | None) -> str:
    """Three significant figures, as in the report's tables; "n/a" for a missing value."""
    if x is None or not np.isfinite(x):
        return "n/a"
    if abs(x) >= 1000:
        return f"{x:.0f}"
    return f"{x:.3g}"


def stats_from_sums(n: np.ndarray, s: np.ndarray, ss: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and sd (n - 1 denominator; NaN for n < 2) from count, sum and sum of squares."""
    n = np.asarray(n, dtype=float)
    s = np.asarray(s, dtype=float)
    ss = np.asarray(ss, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(n > 0, s / n, np.nan)
        var = np.where(n > 1, np.maximum(ss - s * mean, 0.0) / (n - 1), np.nan)
    return mean, np.sqrt(var)


def _combine(frame: pd.DataFrame, prefix: str, by: list[str]) -> pd.DataFrame:
    """Add up the partials ``prefix_n/_s/_ss`` and take the max of ``prefix_max`` per group."""
    cols = [f"{prefix}_{k}" for k in ("n", "s", "ss", "max")]
    grouped = frame.groupby(by, sort=True)[cols]
    agg = grouped.agg({cols[0]: "sum", cols[1]: "sum", cols[2]: "sum", cols[3]: "max"}).reset_index()
    mean, sd = stats_from_sums(agg[cols[0]], agg[cols[1]], agg[cols[2]])
    return pd.DataFrame(
        {**{k: agg[k] for k in by}, "metric": prefix, "n": agg[cols[0]].astype("int64"),
         "mean": mean, "sd": sd, "max": agg[cols[3]].astype(float)}
    )


def _shifted(frame: pd.DataFrame, prefix: str, new_prefix: str, shift) -> pd.DataFrame:
    """Partials ``new_prefix_n/_s/_ss/_max`` of the values of ``prefix`` minus ``shift``
    (a scalar or one value per row): sum(x - c) = s - n c, sum((x - c)^2) = ss - 2 c s + n c^2."""
    n, s, ss, mx = (frame[f"{prefix}_{k}"].astype(float) for k in ("n", "s", "ss", "max"))
    return pd.DataFrame({f"{new_prefix}_n": frame[f"{prefix}_n"], f"{new_prefix}_s": s - n * shift,
                         f"{new_prefix}_ss": ss - 2 * shift * s + n * shift**2,
                         f"{new_prefix}_max": mx - shift}, index=frame.index)


def without_electronics(rollouts: pd.DataFrame, power_partials: pd.DataFrame,
                        p_elec_w: float = DT50M.p_elec_w) -> tuple[pd.DataFrame, pd.DataFrame]:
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
        [power_partials,
         _shifted(power_partials, "power_loss", "power_loss_no_elec", p_elec_w),
         _shifted(power_partials, "total_power", "total_power_no_elec", p_elec_w * joints_per_step)],
        axis=1)
    joint_samples = rollouts[["rollout_id"]].merge(
        power_partials[["rollout_id", "power_loss_n"]], on="rollout_id", how="left")["power_loss_n"]
    energy = (rollouts["total_energy_j"].astype(float).to_numpy()
              - p_elec_w * joint_samples.to_numpy(float) * rollouts["dt_s"].astype(float).to_numpy())
    return rollouts.assign(total_energy_no_elec_j=energy), partials


def _traversal_moments(rollouts: pd.DataFrame, column: str, by: list[str]) -> pd.DataFrame:
    """Per group of ``by``, the partials ``column_n/_s/_ss/_max`` of a per-traversal column."""
    values = rollouts[[*by, column]].dropna().assign(_square=lambda f: f[column] ** 2)
    agg = values.groupby(by).agg(n=(column, "count"), s=(column, "sum"), ss=("_square", "sum"),
                                 max=(column, "max")).reset_index()
    return agg.rename(columns={k: f"{column}_{k}" for k in ("n", "s", "ss", "max")})


def traversal_stats(traversal_partials: pd.DataFrame, rollouts: pd.DataFrame,
                    power_partials: pd.DataFrame) -> pd.DataFrame:
    """Long table (contact, scenario, metric, n, mean, sd, max) of every traversal-table
    metric: sample metrics pooled over all samples of the group, traversal metrics over
    its traversals (outcome flags ``fell``, ``diverged``: mean = fraction of traversals),
    and the loss, total power and total energy without P_elec (:func:`without_electronics`)."""
    by = ["contact", "scenario"]
    rollouts, power_partials = without_electronics(rollouts, power_partials)
    samples = power_partials.merge(rollouts[["rollout_id", *by]], on="rollout_id")
    parts = [_combine(samples, m, by)
             for m in (*SAMPLE_METRICS, "power_loss_no_elec", "total_power_no_elec")]
    parts += [_combine(traversal_partials, m, by) for m in (*TRAVERSAL_COLUMNS, *OUTCOME_FLAGS)]
    parts.append(_combine(_traversal_moments(rollouts, "total_energy_no_elec_j", by),
                          "total_energy_no_elec_j", by))
    out = pd.concat(parts, ignore_index=True)
    rank = list(METRIC_LABELS).index
    return out.sort_values(["scenario", "contact", "metric"], key=lambda c: c.map(rank) if c.name == "metric" else c,
                           ignore_index=True)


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
                row[f"{contact} mean ± sd"] = (f"{fmt(c['mean'])} ({count}/{c['n']})" if c["n"]
                                               else "n/a")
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


# --- Student t quantile, Welch and paired intervals (scipy.stats) ------------------------

def student_t_quantile(p: float, df: float) -> float:
    """The t with P(T <= t) = p for Student's t with ``df`` (> 0) degrees of freedom."""
    if not 0.0 < p < 1.0:
        raise ValueError(f"p must lie in (0, 1), got {p}")
    if df <= 0:
        raise ValueError(f"df must be positive, got {df}")
    return float(scipy.stats.t.ppf(p, df))


@dataclass(frozen=True)
class WelchInterval:
    """A t interval for a difference of means: Welch's for independent samples, or the
    paired one (``df`` = n - 1)."""

    diff: float
    low: float
    high: float
    df: float


def welch_interval(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> WelchInterval | None:
    """Welch t interval for mean(a) - mean(b); None when either sample has fewer than 2
    values. Welch-Satterthwaite df; with both variances 0 the interval is the point."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if len(a) < 2 or len(b) < 2:
        return None
    diff = float(a.mean() - b.mean())
    if a.var() == 0.0 and b.var() == 0.0:
        return WelchInterval(diff, diff, diff, math.nan)
    res = scipy.stats.ttest_ind(a, b, equal_var=False)
    ci = res.confidence_interval(level)
    return WelchInterval(diff, float(ci.low), float(ci.high), float(res.df))


def paired_interval(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> WelchInterval | None:
    """Paired t interval for mean(a - b) over pairs (a_i, b_i), e.g. the rigid and soft
    traversals with the same index (same start pose, command and terrain); pairs with a
    non-finite side are dropped; None with fewer than 2 pairs."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired samples differ in shape: {a.shape} vs {b.shape}")
    keep = np.isfinite(a) & np.isfinite(b)
    d = a[keep] - b[keep]
    if len(d) < 2:
        return None
    diff = float(d.mean())
    if d.var() == 0.0:
        return WelchInterval(diff, diff, diff, float(len(d) - 1))
    ci = scipy.stats.ttest_1samp(d, 0.0).confidence_interval(level)
    return WelchInterval(diff, float(ci.low), float(ci.high), float(len(d) - 1))


# --- across seeds ------------------------------------------------------------------------

def per_run_means(rollouts: pd.DataFrame, power_partials: pd.DataFrame) -> pd.DataFrame:
    """One row per run and scenario: mean over its traversals of the per-traversal
    metrics, and its per-robot mean powers pooled over all its steps."""
    by = ["contact", "scenario", "run_id", "seed"]
    traversal = rollouts.groupby(by)[[m for m in SEED_METRICS if m in rollouts]].mean()
    merged = rollouts[["rollout_id", *by]].merge(power_partials, on="rollout_id")
    sums = merged.groupby(by)[["mech_power_s", "mech_power_n", "total_power_s", "total_power_n"]].sum()
    power = pd.DataFrame({
        "mech_power": sums["mech_power_s"] / sums["mech_power_n"],
        "total_power": sums["total_power_s"] / sums["total_power_n"],
    })
    return traversal.join(power, how="left").reset_index()


def seeds_table(runs: pd.DataFrame, level: float = 0.95) -> ReportTable:
    """Per scenario and metric: across-run mean ± sd (n seeds) per contact, and the
    reference contact minus each other contact with a Welch t interval."""
    contacts = contact_order(runs["contact"])
    others = [c for c in contacts if c != REFERENCE_CONTACT] if REFERENCE_CONTACT in contacts else []
    pct = f"{level * 100:g} %"
    rows, records = [], []
    for scenario in scenario_order(runs["scenario"]):
        sub = runs[runs["scenario"] == scenario]
        for metric, label in SEED_METRICS.items():
            row = {"Scenario": scenario, "Metric": label}
            values = {c: sub.loc[sub["contact"] == c, metric].dropna().to_numpy(float) for c in contacts}
            for c in contacts:
                v = values[c]
                sd = v.std(ddof=1) if len(v) > 1 else math.nan
                row[f"{c} mean ± sd (n seeds)"] = f"{fmt(v.mean() if len(v) else math.nan)} ± {fmt(sd)} ({len(v)})"
                records.append({"scenario": scenario, "metric": metric, "contact": c, "n_seeds": len(v),
                                "mean": v.mean() if len(v) else math.nan, "sd": sd})
            for c in others:
                interval = welch_interval(values[REFERENCE_CONTACT], values[c], level)
                key = f"{REFERENCE_CONTACT} - {c} [{pct} CI]"
                if interval is None:
                    fewest = min(len(values[REFERENCE_CONTACT]), len(values[c]))
                    row[key] = f"n/a ({fewest} seed{'' if fewest == 1 else 's'})"
                    continue
                row[key] = f"{fmt(interval.diff)} [{fmt(interval.low)}, {fmt(interval.high)}]"
                records.append({"scenario": scenario, "metric": metric,
                                "contact": f"{REFERENCE_CONTACT} - {c}", "diff": interval.diff,
                                "ci_low": interval.low, "ci_high": interval.high, "welch_df": interval.df})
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


# --- gait ----------------------------------------------------------------------------------

def rollout_stance(feet: pd.DataFrame, dt_s: float,
                   rule: StanceRule = StanceRule()) -> pd.DataFrame | None:
    """step x leg stance flags of one rollout's foot samples (rows step x foot); None when
    a foot of the robot is missing. Stance is the stored ``contact`` flag (the evaluation's
    stance rule), or, where it is NULL, ``rule`` applied to the stored normal force: the
    same rule whatever the contact model."""
    if feet.empty or not set(FOOT_NAMES) <= set(feet["foot"]):
        return None
    wide = feet.pivot(index="step", columns="foot")
    stored = wide["contact"][list(FOOT_NAMES)]
    if stored.isna().to_numpy().any():
        force = wide["normal_force_n"][list(FOOT_NAMES)].to_numpy(float)
        flags = stance_from_force(force, dt_s, rule)
    else:
        flags = stored.to_numpy().astype(bool)
    return pd.DataFrame(flags, index=wide.index, columns=list(LEGS))


def rollout_gait(feet: pd.DataFrame, dt_s: float,
                 rule: StanceRule = StanceRule()) -> dict[str, float | str] | None:
    """:func:`gait_summary` of one rollout's foot samples (rows step x foot), stance by
    :func:`rollout_stance`; None when a foot of the robot is missing."""
    stance = rollout_stance(feet, dt_s, rule)
    if stance is None:
        return None
    contact = stance.to_numpy()
    wide = feet.pivot(index="step", columns="foot")
    pos = np.stack([wide[f"foot_{axis}_m"][list(FOOT_NAMES)].to_numpy(float) for axis in "xyz"], axis=-1)
    slip = wide["slip_speed_m_s"][list(FOOT_NAMES)].to_numpy(float)
    return gait_summary(contact, pos, slip, dt_s, feet=LEGS)


def gait_table(gaits: pd.DataFrame) -> ReportTable:
    """Per scenario and contact model: gait parameters averaged over rollouts (NaN
    rollouts skipped) and the most common gait class with its share."""
    rows, records = [], []
    for (scenario, contact), grp in gaits.groupby(["scenario", "contact"], sort=True):
        means = grp[list(GAIT_COLUMNS)].mean(skipna=True)
        counts = grp["gait"].value_counts()
        top = sorted(counts.index, key=lambda g: (-counts[g], g))[0]
        rows.append({"Scenario": scenario, "Contact": contact, "Traversals": len(grp),
                     **{label: fmt(means[k]) for k, label in GAIT_COLUMNS.items()},
                     "Most common gait": f"{top} ({counts[top]}/{len(grp)})"})
        records.append({"scenario": scenario, "contact": contact, "traversals": len(grp),
                        **means.to_dict(), "gait": top, "gait_count": int(counts[top])})
    display = pd.DataFrame(rows)
    if not display.empty:
        rank = {"Scenario": scenario_order(display["Scenario"]), "Contact": contact_order(display["Contact"])}
        display = display.sort_values(["Scenario", "Contact"], key=lambda c: c.map(rank[c.name].index))
        display = display.set_index(["Scenario", "Contact"])
    return ReportTable(
        name="gait",
        title="Gait per contact model and scenario: means over traversals of the per-rollout "
              "means over feet (lunarexp.analysis.gait.gait_summary)",
        display=display,
        data=pd.DataFrame(records),
    )


# --- outliers ------------------------------------------------------------------------------

OUTLIER_METRICS = {
    "total_energy_j": "total energy (J, per traversal)",
    "total_power_max": "peak total power (W, per robot)",
}


def outliers_table(rollouts: pd.DataFrame, power_partials: pd.DataFrame,
                   n_mads: float = OUTLIER_MADS) -> ReportTable:
    """Traversals with a value > median + n_mads x MAD (scaled, see module docstring) of
    their contact and scenario, with what it takes to replay them."""
    keys = ["run_id", "contact", "seed", "scenario", "traversal_index", "eval_seed", "rollout_id"]
    frame = rollouts.merge(power_partials[["rollout_id", "total_power_max"]], on="rollout_id", how="left")
    found = []
    for (contact, scenario), grp in frame.groupby(["contact", "scenario"], sort=True):
        for metric in OUTLIER_METRICS:
            values = grp[metric].astype(float)
            median = values.median()
            mad = MAD_TO_SD * (values - median).abs().median()
            threshold = median + n_mads * mad
            hit = grp[values > threshold]
            for _, row in hit.iterrows():
                found.append({**{k: row[k] for k in keys}, "metric": metric,
                              "value": float(row[metric]), "median": median, "threshold": threshold})
    data = pd.DataFrame(found, columns=[*keys, "metric", "value", "median", "threshold"])
    display = data.assign(
        metric=data["metric"].map(OUTLIER_METRICS),
        value=data["value"].map(fmt), median=data["median"].map(fmt),
        threshold=data["threshold"].map(fmt),
    ).rename(columns={"traversal_index": "index"}).set_index("run_id")
    title = (f"Outliers: traversals with total energy or peak per-robot total power > median + "
             f"{n_mads:g} MAD of their contact and scenario (MAD scaled by {MAD_TO_SD} to "
             "estimate sd); replay with the run's checkpoint, the scenario, index and eval_seed")
    notes = [] if len(data) else ["No outliers."]
    return ReportTable(name="outliers", title=title, display=display, data=data, notes=notes)


# --- rendering -----------------------------------------------------------------------------

_LATEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                  "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\^{}"}


def _latex_escape(value: object) -> str:
    escaped = "".join(_LATEX_SPECIAL.get(ch, ch) for ch in str(value))
    return escaped.replace("±", r"$\pm$")


def render(table: ReportTable, fmt_name: str) -> str:
    """The table as markdown (with its title as a heading), LaTeX (booktabs tabular in a
    table float with its title as caption) or CSV (of ``data``)."""
    if fmt_name == "csv":
        return table.data.to_csv(index=False)
    frame = table.display.reset_index()
    if fmt_name == "markdown":
        body = tabulate(frame, headers="keys", tablefmt="github", showindex=False, disable_numparse=True) if len(frame) else ""
        notes = "".join(f"\n{n}\n" for n in table.notes)
        return f"## {table.title}\n\n{body}\n{notes}"
    if fmt_name == "latex":
        # tabulate escapes LaTeX's special characters; ± then becomes math mode.
        body = tabulate(frame, headers="keys", tablefmt="latex_booktabs", showindex=False,
                        disable_numparse=True) if len(frame) else ""
        body = body.replace("±", r"$\pm$")
        notes = "".join(f"{_latex_escape(n)}\n" for n in table.notes)
        return (f"\\begin{{table}}[!ht]\n\\centering\n\\caption{{{_latex_escape(table.title)}}}\n"
                f"\\label{{tab:{table.name}}}\n{body}\n{notes}\\end{{table}}\n")
    raise ValueError(f"unknown format {fmt_name!r}; use markdown, latex or csv")


FILE_SUFFIXES = {"markdown": ".md", "latex": ".tex", "csv": ".csv"}
