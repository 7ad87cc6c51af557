"""The study's effects: paired differences between cells, with t intervals over seeds.

A cell is one policy (arm, seed) on one ground (:mod:`lunarexp.study.record`); its value
for a metric at a speed (scenario) is the policy's mean over its traversals there of the
per-traversal value: the traversal's mean over its samples (torque per joint, powers per
robot, the loss and total power without the drives' constant P_elec, as the report's
tables), the traversal's peak for the ``_max`` metrics, and the rollout columns and gait
summary otherwise (the report tables' definitions: lunarexp.report.tables). An effect is
a contrast of two cells, minuend minus subtrahend, taken seed by seed (both policies of a
seed walk the same commands, start poses and terrain); its estimate is the mean of the
per-seed differences, its interval the paired t interval over them,
mean +- t(0.975, n - 1) sd / sqrt(n) (:func:`lunarexp.report.tables.stats.paired_interval`).

Effects (:func:`contrasts`):

- ``report``: a soil-trained policy on its soil minus the rigid policy on rigid ground,
  the report's own comparison (training and ground change together);
- ``ground``: the same policy on a soil ground minus on rigid ground;
- ``policy``: a soil-trained policy minus the budget-matched rigid one (R_plus), on one
  ground: what training on soil changed, at an equal training budget;
- ``budget``: R_plus minus R on rigid ground: what the soil phase's extra iterations
  alone changed;
- ``zeta``: the soil-minus-rigid difference at the high zeta minus that at the low zeta;
  per policy it is the policy on the high-zeta ground minus on the low-zeta ground, and
  for the trained comparison the high-zeta soil arm on its ground minus the low-zeta one
  on its own.

``report_sign`` is the report's soil-minus-rigid sign (:mod:`lunarexp.study.claims`) for
the effects that contrast soil with rigid (report, ground, policy); ``agrees`` is
``unresolved`` when the interval contains 0 (or there is none: fewer than 2 seeds),
``no claim`` when the report gives no sign, else ``yes`` or ``no``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from sqlalchemy import Connection

from lunarexp.report import gait_per_rollout
from lunarexp.report.evaluations import evaluation_power_partials, evaluation_rollouts
from lunarexp.report.tables.common import ReportTable, fmt
from lunarexp.report.tables.stats import paired_interval
from lunarexp.report.tables.traversal import without_electronics
from lunarexp.study.claims import REPORT_SIGNS, report_sign
from lunarexp.study.definition import StudyConfig, enabled_arms

LEVEL = 0.95
"""Confidence level of every interval."""

METRICS: dict[str, str] = {
    "abs_torque": "Mean |joint torque| (N m, per joint)",
    "abs_torque_max": "Peak |joint torque| (N m, per joint; per traversal)",
    "mech_power": "Mechanical power (W, per robot)",
    "mech_power_max": "Peak mechanical power (W, per robot; per traversal)",
    "power_loss_no_elec": "Power loss without P_elec (W, per joint)",
    "power_loss_no_elec_max": "Peak power loss without P_elec (W, per joint; per traversal)",
    "total_power_no_elec": "Total power without P_elec (W, per robot)",
    "total_power_no_elec_max": "Peak total power without P_elec (W, per robot; per traversal)",
    "distance_m": "Distance (m, per traversal)",
    "total_energy_no_elec_j": "Total energy without P_elec (J, per traversal)",
    "mcot": "MCOT (-, per traversal)",
    "net_tracking_error": "Net tracking error (-, per traversal)",
    "duty_factor": "Duty factor (-)",
    "stride_length_m": "Stride length (m)",
    "slip_m_s": "Slip (m/s)",
}
"""Metric key -> label: the report's Tables 5 and 6 (mean, and peak for the sample
metrics), then tracking and gait."""

_SAMPLE_METRICS = ("abs_torque", "mech_power", "power_loss_no_elec", "total_power_no_elec")
_GAIT_METRICS = ("duty_factor", "stride_length_m", "slip_m_s")
KEY_COLUMNS = ["metric", "speed", "effect", "arm", "ground"]
"""The columns that name an effect row (``effects.csv`` and ``effects_by_seed.csv``)."""
EFFECTS = ("report", "ground", "policy", "budget", "zeta")


@dataclass(frozen=True)
class Contrast:
    """One effect: the cell (arm, ground) ``minuend`` minus the cell ``subtrahend``."""

    effect: str
    arm: str
    """The arm (or arms) the row is about, as shown."""
    ground: str
    """The ground (or grounds) the row is about, as shown."""
    minuend: tuple[str, str]
    subtrahend: tuple[str, str]
    signed: bool
    """Whether the contrast is soil minus rigid, so the report's sign applies."""

    @property
    def text(self) -> str:
        """``S@soft - R@rigid``."""
        return f"{self.minuend[0]}@{self.minuend[1]} - {self.subtrahend[0]}@{self.subtrahend[1]}"


def contrasts(study: StudyConfig) -> list[Contrast]:
    """Every effect the study defines among its enabled arms (module docstring)."""
    roles, enabled = study.effects, set(enabled_arms(study))
    evaluated = [a for a in study.evaluated_arms if a in enabled]
    rigid = roles.rigid_ground
    soils = [g for g in study.grounds if g != rigid]
    out: list[Contrast] = []
    pairs = [(arm, roles.rigid_arm, ground) for arm, ground in roles.soil_arms.items()]
    pairs += [(arm, rigid_arm, _home(study, arm)) for arm, rigid_arm in roles.variant_pairs.items()]
    for arm, rigid_arm, ground in pairs:
        if {arm, rigid_arm} <= enabled:
            out.append(
                Contrast(
                    "report",
                    f"{arm} vs {rigid_arm}",
                    ground,
                    (arm, ground),
                    (rigid_arm, rigid),
                    True,
                )
            )
    for arm in evaluated:
        out += [Contrast("ground", arm, g, (arm, g), (arm, rigid), True) for g in soils]
    if roles.budget_arm in evaluated:
        for arm in (a for a in roles.soil_arms if a in evaluated):
            out += [
                Contrast(
                    "policy",
                    f"{arm} vs {roles.budget_arm}",
                    g,
                    (arm, g),
                    (roles.budget_arm, g),
                    True,
                )
                for g in study.grounds
            ]
    if {roles.budget_arm, roles.rigid_arm} <= enabled:
        out.append(
            Contrast(
                "budget",
                f"{roles.budget_arm} vs {roles.rigid_arm}",
                rigid,
                (roles.budget_arm, rigid),
                (roles.rigid_arm, rigid),
                False,
            )
        )
    low, high = roles.zeta_grounds
    if {low, high} <= set(study.grounds):
        out += [
            Contrast("zeta", arm, f"{high} vs {low}", (arm, high), (arm, low), False)
            for arm in evaluated
        ]
    trained = {g: a for a, g in roles.soil_arms.items() if a in enabled}
    if low in trained and high in trained:
        out.append(
            Contrast(
                "zeta",
                f"{trained[high]} vs {trained[low]}",
                "home",
                (trained[high], high),
                (trained[low], low),
                False,
            )
        )
    return out


def _home(study: StudyConfig, arm: str) -> str:
    """The contact preset an arm trains on (its last ``contact=`` override)."""
    contact = "rigid"
    for override in study.arms[arm].overrides:
        key, _, value = override.partition("=")
        if key == "contact":
            contact = value
    return contact


def rollout_metrics(
    rollouts: pd.DataFrame, power_partials: pd.DataFrame, gaits: pd.DataFrame | None
) -> pd.DataFrame:
    """One row per rollout: ``rollout_id``, ``evaluation_id``, ``scenario`` and each
    :data:`METRICS` value of that traversal (NaN where it was not recorded)."""
    rollouts, partials = without_electronics(rollouts, power_partials)
    values = pd.DataFrame({"rollout_id": partials["rollout_id"]})
    for metric in _SAMPLE_METRICS:
        with np.errstate(invalid="ignore", divide="ignore"):
            values[metric] = partials[f"{metric}_s"] / partials[f"{metric}_n"]
        values[f"{metric}_max"] = partials[f"{metric}_max"]
    out = rollouts[
        [
            "rollout_id",
            "evaluation_id",
            "scenario",
            "distance_m",
            "total_energy_no_elec_j",
            "mcot",
            "net_tracking_error",
        ]
    ].merge(values, on="rollout_id", how="left")
    if gaits is not None and not gaits.empty:
        out = out.merge(gaits[["rollout_id", *_GAIT_METRICS]], on="rollout_id", how="left")
    for metric in METRICS:
        out[metric] = out[metric].astype(float) if metric in out else math.nan
    return out[["rollout_id", "evaluation_id", "scenario", *METRICS]]


def read_cell_values(conn: Connection, cells: pd.DataFrame, gait: bool = True) -> pd.DataFrame:
    """Per completed cell (columns arm, seed, ground, evaluation_id) and scenario: each
    metric's mean over the cell's traversals, long format (arm, seed, ground, speed,
    metric, value, traversals)."""
    ids = [int(i) for i in cells["evaluation_id"]]
    rollouts = evaluation_rollouts(conn, ids)
    partials = evaluation_power_partials(conn, ids)
    gaits = gait_per_rollout(conn, rollouts.assign(contact="")) if gait else None
    return cell_values(cells, rollout_metrics(rollouts, partials, gaits))


def cell_values(cells: pd.DataFrame, metrics: pd.DataFrame) -> pd.DataFrame:
    """:func:`read_cell_values` from the per-rollout ``metrics`` (:func:`rollout_metrics`)."""
    keys = cells[["arm", "seed", "ground", "evaluation_id"]].astype({"evaluation_id": "int64"})
    merged = keys.merge(metrics, on="evaluation_id")
    grouped = merged.groupby(["arm", "seed", "ground", "scenario"], sort=True)
    means = grouped[list(METRICS)].mean()
    long = means.reset_index().melt(
        id_vars=["arm", "seed", "ground", "scenario"], var_name="metric", value_name="value"
    )
    counts = grouped.size().rename("traversals").reset_index()
    return long.merge(counts, on=["arm", "seed", "ground", "scenario"]).rename(
        columns={"scenario": "speed"}
    )


def compute_effects(
    values: pd.DataFrame, study_contrasts: list[Contrast], speeds: list[str], level: float = LEVEL
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(effects, effects_by_seed) of every contrast, metric and speed from the cell values
    (:func:`cell_values`). Every row is there whatever has finished: one without seeds on
    both sides has n_seeds 0 and NaN estimate."""
    indexed = values.set_index(["arm", "ground", "speed", "metric", "seed"])["value"].sort_index()
    rows, by_seed = [], []
    for c in study_contrasts:
        for speed in speeds:
            for metric in METRICS:
                a = _side(indexed, c.minuend, speed, metric)
                b = _side(indexed, c.subtrahend, speed, metric)
                paired = pd.concat({"minuend": a, "subtrahend": b}, axis=1).dropna()
                key = {
                    "metric": metric,
                    "speed": speed,
                    "effect": c.effect,
                    "arm": c.arm,
                    "ground": c.ground,
                }
                by_seed += [
                    {
                        **key,
                        "seed": int(seed),
                        "value": p.minuend - p.subtrahend,
                        "minuend": p.minuend,
                        "subtrahend": p.subtrahend,
                    }
                    for seed, p in paired.iterrows()
                ]
                rows.append(
                    {
                        **key,
                        "contrast": c.text,
                        **_interval(paired["minuend"], paired["subtrahend"], level),
                        **_sign(metric, speed, c.signed),
                    }
                )
    effects = pd.DataFrame(rows)
    effects["agrees"] = [
        agreement(r.ci_low, r.ci_high, r.estimate, r.report_sign)
        for r in effects.itertuples(index=False)
    ]
    return effects, pd.DataFrame(
        by_seed, columns=[*KEY_COLUMNS, "seed", "value", "minuend", "subtrahend"]
    )


def _side(indexed: pd.Series, cell: tuple[str, str], speed: str, metric: str) -> pd.Series:
    """The per-seed values (indexed by seed) of one cell (arm, ground) at ``speed`` for
    ``metric``."""
    try:
        return indexed.loc[(cell[0], cell[1], speed, metric)]
    except KeyError:
        return pd.Series(dtype=float)


def _interval(a: pd.Series, b: pd.Series, level: float) -> dict[str, float | int]:
    n = len(a)
    estimate = float((a - b).mean()) if n else math.nan
    interval = paired_interval(a.to_numpy(float), b.to_numpy(float), level) if n >= 2 else None
    return {
        "estimate": estimate,
        "ci_low": math.nan if interval is None else interval.low,
        "ci_high": math.nan if interval is None else interval.high,
        "n_seeds": n,
    }


def _sign(metric: str, speed: str, signed: bool) -> dict[str, str]:
    sign = report_sign(metric, speed) if signed else None
    return {
        "report_sign": {None: "", 1: "+", -1: "-"}[sign],
        "report_source": REPORT_SIGNS[metric].source if signed and sign is not None else "",
    }


def agreement(ci_low: float, ci_high: float, estimate: float, report_sign_text: str) -> str:
    """``unresolved`` (no interval, or it contains 0), ``no claim`` (no report sign), or
    ``yes`` / ``no``: whether the estimate has the report's sign."""
    if not (np.isfinite(ci_low) and np.isfinite(ci_high)) or ci_low <= 0.0 <= ci_high:
        return "unresolved"
    if not report_sign_text:
        return "no claim"
    return "yes" if (estimate > 0) == (report_sign_text == "+") else "no"


def effects_table(effects: pd.DataFrame, notes: list[str] | None = None) -> ReportTable:
    """The effects as a report table: one row per effect, metric and speed."""
    pct = f"{LEVEL * 100:g} %"
    display = pd.DataFrame(
        {
            "Effect": effects["effect"],
            "Arm": effects["arm"],
            "Ground": effects["ground"],
            "Metric": effects["metric"].map(METRICS),
            "Speed": effects["speed"],
            f"Estimate [{pct} CI]": [
                "n/a"
                if not np.isfinite(r.estimate)
                else (
                    f"{fmt(r.estimate)} [{fmt(r.ci_low)}, {fmt(r.ci_high)}]"
                    if np.isfinite(r.ci_low)
                    else fmt(r.estimate)
                )
                for r in effects.itertuples(index=False)
            ],
            "Seeds": effects["n_seeds"].astype(int),
            "Report sign": effects["report_sign"],
            "Agrees": effects["agrees"],
        }
    )
    counts = effects[effects["report_sign"] != ""]["agrees"].value_counts()
    summary = (
        f"Of {int(counts.sum())} rows with a report sign: {int(counts.get('yes', 0))} "
        f"agree, {int(counts.get('no', 0))} disagree, "
        f"{int(counts.get('unresolved', 0))} unresolved (the interval contains 0 or "
        "there are fewer than 2 seeds)."
    )
    return ReportTable(
        name="effects",
        title=f"Effects: paired differences of per-seed means with {pct} t intervals over "
        "seeds (report: soil policy on its soil - rigid policy on rigid; ground: "
        "same policy on soil - on rigid; policy: soil-trained - budget-matched rigid "
        "on one ground; budget: R_plus - R on rigid; zeta: high - low zeta)",
        display=display.set_index(["Effect", "Arm", "Ground"]),
        data=effects,
        notes=[summary, *(notes or [])],
    )
