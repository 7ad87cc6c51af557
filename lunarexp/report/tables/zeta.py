"""Soil sensitivity: each granular-trained policy's traversal metrics against the zeta it
was evaluated at.

Rows come from a policy's home evaluation on granular ground and from its evaluations that
change only the soil (override keys within :data:`ZETA_OVERRIDE_KEYS`: another contact
preset, another zeta, another number of traversals), on granular ground (rigid has no
zeta). A preset is a ground evaluated at its preset's own zeta (no ``contact.zeta``
override): those zetas are marked on the figure with the preset's name.

zeta means a different thing in each granular model (Li's RFT: the vertical stress per
metre of depth of a horizontal plate; 3D-RFT: the media scale xi_n, of which a horizontal
plate gets 0.876), so each model is a line of its own: a policy's points on 3D-RFT
ground are never joined to its points on Li's RFT ground.
"""

from __future__ import annotations

import pandas as pd

from lunarexp.report.tables.common import ReportTable, fmt, scenario_order

ZETA_METRICS = {
    "total_energy_j": "Total energy (J, per traversal)",
    "mcot": "MCOT (-, per traversal)",
    "net_tracking_error": "Net tracking error (-, per traversal)",
    "fell": "Falls (fraction of traversals)",
    "mean_sinkage_m": "Mean sinkage (m, feet in the soil)",
}

ZETA_OVERRIDE_KEYS = frozenset({"contact", "contact.zeta", "scale.eval_traversals"})
"""Override keys an evaluation may have and still be a point of the zeta figure."""


def zeta_points(rollouts: pd.DataFrame) -> pd.DataFrame:
    """Per policy run, evaluated zeta and scenario: the mean of each :data:`ZETA_METRICS`
    over the traversals (several evaluations at one zeta pooled), ``traversals``, the
    ``policy`` label (run id, trained preset, seed) and ``preset`` (the ground's name where
    it was evaluated at its preset's zeta, else empty)."""
    keep = rollouts["eval_zeta"].notna() & (
        rollouts["home"]
        | rollouts["override_keys"].map(lambda keys: bool(keys) and set(keys) <= ZETA_OVERRIDE_KEYS)
    )
    frame = rollouts[keep].copy()
    columns = ["run_id", "policy", "eval_zeta", "scenario", *ZETA_METRICS, "traversals", "preset"]
    if frame.empty:
        return pd.DataFrame(columns=columns)
    frame["policy"] = [
        f"run {r}: {t}, seed {s}" + ("" if k == "rft" else f", on {k}")
        for r, t, s, k in zip(
            frame["run_id"], frame["trained_on"], frame["seed"], frame["eval_kind"], strict=True
        )
    ]
    at_preset = ~frame["override_keys"].map(lambda keys: "contact.zeta" in keys)
    frame["preset"] = frame["evaluated_on"].where(at_preset, "")
    grouped = frame.groupby(["run_id", "policy", "eval_zeta", "scenario"], sort=True)
    points = grouped[list(ZETA_METRICS)].mean()
    points["traversals"] = grouped.size()
    points["preset"] = grouped["preset"].agg(lambda p: ", ".join(sorted(set(p) - {""})))
    return points.reset_index()[columns]


def zeta_table(points: pd.DataFrame, scenario: str) -> ReportTable:
    """Rows = (policy, zeta), columns = :data:`ZETA_METRICS`, for one scenario."""
    sub = points[points["scenario"] == scenario].sort_values(["run_id", "eval_zeta"])
    display = pd.DataFrame(
        {label: [fmt(v) for v in sub[metric]] for metric, label in ZETA_METRICS.items()},
        index=pd.MultiIndex.from_arrays(
            [
                sub["policy"],
                [
                    f"{z:.3g}".replace("e+0", "e") + (f" ({p})" if p else "")
                    for z, p in zip(sub["eval_zeta"], sub["preset"], strict=True)
                ],
            ],
            names=["Policy", "zeta, N/m^3"],
        ),
    )
    display["Traversals"] = [str(int(n)) for n in sub["traversals"]]
    return ReportTable(
        name=f"zeta_{scenario}",
        title=f"Soil sensitivity, scenario '{scenario}': each granular policy's means over "
        "its traversals at each evaluated zeta (presets named)",
        display=display,
        data=sub.reset_index(drop=True),
    )


def zeta_tables(points: pd.DataFrame) -> list[ReportTable]:
    """:func:`zeta_table` of every scenario, the report's order."""
    return [zeta_table(points, s) for s in scenario_order(points["scenario"])]
