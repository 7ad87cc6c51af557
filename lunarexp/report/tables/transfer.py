"""The transfer matrix: policies trained on one ground, evaluated on each other ground.

Rows are the ground a policy was trained on, columns the ground it walked (a ground is a
contact preset, with its zeta when one preset name appears with several); the diagonal
is each policy's home evaluation. Only evaluations that change the ground alone enter
(override keys within :data:`MATRIX_OVERRIDE_KEYS`): a terrain or friction override is
another experiment. Per scenario, cell and metric (:data:`MATRIX_METRICS`):

- the mean over policies (one per seed) of each policy's mean over its traversals, with a
  95 % t interval over the policies; with one policy the interval is over its traversals
  (marked "trav.");
- off the diagonal, the paired difference against the diagonal, policy by policy (the
  same policy on its home ground), with its paired t interval: over policies, or with one
  policy over its traversals paired by index (the same command, start pose and terrain).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from lunarexp.report.tables.common import REFERENCE_CONTACT, ReportTable, fmt, scenario_order
from lunarexp.report.tables.stats import paired_interval

MATRIX_METRICS = {
    "fell": "Falls (fraction of traversals)",
    "net_tracking_error": "Net tracking error (-, per traversal)",
    "total_energy_j": "Total energy (J, per traversal)",
    "mcot": "MCOT (-, per traversal)",
}

MATRIX_OVERRIDE_KEYS = frozenset({"contact", "scale.eval_traversals"})
"""Override keys an evaluation may have and still be a cell of the matrix: another contact
preset, another number of traversals."""


def ground_labels(frame: pd.DataFrame) -> tuple[pd.Series, pd.Series]:
    """(trained, evaluated) ground label per row of a :mod:`lunarexp.report.evaluations`
    frame: the preset name, with its zeta added where that name comes with several."""
    names = pd.concat([frame["trained_on"], frame["evaluated_on"]], ignore_index=True)
    zetas = pd.concat([frame["trained_zeta"], frame["eval_zeta"]], ignore_index=True)
    distinct = pd.DataFrame({"name": names, "zeta": zetas.fillna(-1.0)}).drop_duplicates()
    several = set(distinct["name"][distinct["name"].duplicated()])

    def label(name: str, zeta: float) -> str:
        return (
            f"{name} (zeta {zeta:.3g})".replace("e+0", "e")
            if name in several and np.isfinite(zeta)
            else name
        )

    return (
        pd.Series(
            [label(n, z) for n, z in zip(frame["trained_on"], frame["trained_zeta"], strict=True)],
            index=frame.index,
        ),
        pd.Series(
            [label(n, z) for n, z in zip(frame["evaluated_on"], frame["eval_zeta"], strict=True)],
            index=frame.index,
        ),
    )


def matrix_rollouts(rollouts: pd.DataFrame) -> pd.DataFrame:
    """The rollouts of home evaluations and of evaluations that change only the ground,
    with ``trained`` and ``evaluated`` ground labels (home rows: evaluated = trained)."""
    keep = rollouts["home"] | rollouts["override_keys"].map(
        lambda keys: bool(keys) and set(keys) <= MATRIX_OVERRIDE_KEYS
    )
    frame = rollouts[keep].copy()
    frame["trained"], frame["evaluated"] = ground_labels(frame)
    frame.loc[frame["home"], "evaluated"] = frame.loc[frame["home"], "trained"]
    # A non-home evaluation on the policy's own ground would be a second diagonal.
    return frame[frame["home"] | (frame["evaluated"] != frame["trained"])]


def _order(grounds) -> list[str]:
    unique = sorted(set(grounds))
    return sorted(unique, key=lambda g: (g != REFERENCE_CONTACT, g))


def _mean_interval(per_policy: np.ndarray, per_traversal: np.ndarray, level: float):
    """(mean, low, high, over): over policies, or over traversals with one policy."""
    values, over = (per_policy, "seeds") if len(per_policy) > 1 else (per_traversal, "trav.")
    values = values[np.isfinite(values)]
    if len(values) == 0:
        return math.nan, math.nan, math.nan, over
    interval = paired_interval(values, np.zeros_like(values), level)
    if interval is None:
        return float(values.mean()), math.nan, math.nan, over
    return interval.diff, interval.low, interval.high, over


def _diff_interval(cell: pd.DataFrame, home: pd.DataFrame, metric: str, level: float):
    """Paired (cell - home) over policies, or over traversals by index with one policy;
    None without pairs."""
    by_policy = (
        cell.groupby("run_id")[metric]
        .mean()
        .to_frame("a")
        .join(home.groupby("run_id")[metric].mean().rename("b"), how="inner")
    )
    if len(by_policy) > 1:
        return paired_interval(by_policy["a"], by_policy["b"], level), "seeds"
    if len(by_policy) == 0:
        return None, "seeds"
    keys = ["run_id", "traversal_index"]
    pairs = (
        cell.groupby(keys)[metric]
        .mean()
        .to_frame("a")
        .join(home.groupby(keys)[metric].mean().rename("b"), how="inner")
    )
    return paired_interval(pairs["a"], pairs["b"], level), "trav."


def transfer_matrix_table(frame: pd.DataFrame, scenario: str, level: float = 0.95) -> ReportTable:
    """Rows = (trained on, metric), columns = evaluated on (the mean [interval] (n
    policies)) and, off the diagonal, the difference from home; ``frame`` is
    :func:`matrix_rollouts` output."""
    pct = f"{level * 100:g} %"
    sub = frame[frame["scenario"] == scenario]
    trained, evaluated = _order(sub["trained"]), _order(sub["evaluated"])
    rows, records = {}, []
    for t in trained:
        home = sub[(sub["trained"] == t) & sub["home"]]
        for metric, label in MATRIX_METRICS.items():
            row = {}
            for e in evaluated:
                cell = (
                    home
                    if e == t
                    else sub[(sub["trained"] == t) & (sub["evaluated"] == e) & ~sub["home"]]
                )
                per_policy = cell.groupby("run_id")[metric].mean().to_numpy(float)
                mean, low, high, over = _mean_interval(
                    per_policy, cell[metric].to_numpy(float), level
                )
                row[f"on {e}"] = (
                    ""
                    if cell.empty
                    else f"{fmt(mean)} [{fmt(low)}, {fmt(high)}] "
                    f"({len(per_policy)}{'' if over == 'seeds' else ', trav.'})"
                )
                record = {
                    "scenario": scenario,
                    "trained_on": t,
                    "evaluated_on": e,
                    "metric": metric,
                    "policies": len(per_policy),
                    "mean": mean,
                    "ci_low": low,
                    "ci_high": high,
                    "interval_over": over,
                }
                if e != t and not cell.empty:
                    interval, d_over = _diff_interval(cell, home, metric, level)
                    row[f"on {e} - home"] = (
                        "n/a"
                        if interval is None
                        else f"{fmt(interval.diff)} [{fmt(interval.low)}, "
                        f"{fmt(interval.high)}]" + ("" if d_over == "seeds" else " trav.")
                    )
                    record.update(
                        diff=np.nan if interval is None else interval.diff,
                        diff_low=np.nan if interval is None else interval.low,
                        diff_high=np.nan if interval is None else interval.high,
                        diff_over=d_over,
                    )
                if not cell.empty:
                    records.append(record)
            rows[(t, label)] = row
    columns = [c for e in evaluated for c in (f"on {e}", f"on {e} - home")]
    display = pd.DataFrame.from_dict(rows, orient="index")
    display = display.reindex(columns=[c for c in columns if c in display.columns]).fillna("")
    if len(display):
        display.index = pd.MultiIndex.from_tuples(display.index, names=["Trained on", "Metric"])
    data = pd.DataFrame.from_records(records)
    one_policy = bool(len(data)) and (data["interval_over"] == "trav.").any()
    return ReportTable(
        name=f"transfer_{scenario}",
        title=f"Transfer matrix, scenario '{scenario}': rows = ground trained on, columns = "
        f"ground evaluated on; mean over policies (seeds) [{pct} CI] (n), and the "
        "paired difference from the same policies on their home ground (the diagonal)",
        display=display,
        data=data,
        notes=[
            "trav.: one policy in the cell, so the interval is over its traversals "
            "(evaluation noise only, not training seeds)."
        ]
        if one_policy
        else [],
    )


def transfer_tables(frame: pd.DataFrame, level: float = 0.95) -> list[ReportTable]:
    """:func:`transfer_matrix_table` of every scenario, the report's order."""
    return [transfer_matrix_table(frame, s, level) for s in scenario_order(frame["scenario"])]
