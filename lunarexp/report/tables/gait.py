"""The gait table: gait parameters and gait class per contact model and scenario.

Stance per rollout is the stored ``contact`` flag of each foot sample (the evaluation's
stance rule) or, where it is NULL, the same rule applied to the stored normal force
(:mod:`lunarexp.analysis.gait`), whatever the contact model. Feet are the robot's legs
(:data:`lunarexp.robot.model.LEGS`) in its order; the record names their samples
``<leg>_foot``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from lunarexp.analysis.gait import StanceRule, gait_summary, stance_from_force
from lunarexp.report.tables.common import ReportTable, contact_order, fmt, scenario_order
from lunarexp.robot.model import LEGS

GAIT_COLUMNS = {
    "duty_factor": "Duty factor (-)",
    "stride_length_m": "Stride length (m)",
    "stride_frequency_hz": "Stride frequency (Hz)",
    "swing_height_m": "Swing height (m)",
    "swing_clearance_m": "Swing clearance above the surface (m)",
    "slip_m_s": "Slip (m/s)",
}
FOOT_NAMES = tuple(f"{leg}_foot" for leg in LEGS)


def rollout_stance(
    feet: pd.DataFrame, dt_s: float, rule: StanceRule = StanceRule()
) -> pd.DataFrame | None:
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


def rollout_gait(
    feet: pd.DataFrame, dt_s: float, rule: StanceRule = StanceRule()
) -> dict[str, float | str] | None:
    """:func:`gait_summary` of one rollout's foot samples (rows step x foot), stance by
    :func:`rollout_stance`; None when a foot of the robot is missing."""
    stance = rollout_stance(feet, dt_s, rule)
    if stance is None:
        return None
    contact = stance.to_numpy()
    wide = feet.pivot(index="step", columns="foot")
    pos = np.stack(
        [wide[f"foot_{axis}_m"][list(FOOT_NAMES)].to_numpy(float) for axis in "xyz"], axis=-1
    )
    slip = wide["slip_speed_m_s"][list(FOOT_NAMES)].to_numpy(float)
    sinkage = (
        wide["sinkage_m"][list(FOOT_NAMES)].to_numpy(float) if "sinkage_m" in feet.columns else None
    )  # none stored: rigid ground
    return gait_summary(contact, pos, slip, dt_s, feet=LEGS, sinkage_m=sinkage)


def gait_table(gaits: pd.DataFrame) -> ReportTable:
    """Per scenario and contact model: gait parameters averaged over rollouts (NaN
    rollouts skipped) and the most common gait class with its share."""
    rows, records = [], []
    for (scenario, contact), grp in gaits.groupby(["scenario", "contact"], sort=True):
        means = grp[list(GAIT_COLUMNS)].mean(skipna=True)
        counts = grp["gait"].value_counts()
        top = sorted(counts.index, key=lambda g: (-counts[g], g))[0]
        rows.append(
            {
                "Scenario": scenario,
                "Contact": contact,
                "Traversals": len(grp),
                **{label: fmt(means[k]) for k, label in GAIT_COLUMNS.items()},
                "Most common gait": f"{top} ({counts[top]}/{len(grp)})",
            }
        )
        records.append(
            {
                "scenario": scenario,
                "contact": contact,
                "traversals": len(grp),
                **means.to_dict(),
                "gait": top,
                "gait_count": int(counts[top]),
            }
        )
    display = pd.DataFrame(rows)
    if not display.empty:
        rank = {
            "Scenario": scenario_order(display["Scenario"]),
            "Contact": contact_order(display["Contact"]),
        }
        display = display.sort_values(
            ["Scenario", "Contact"], key=lambda c: c.map(rank[c.name].index)
        )
        display = display.set_index(["Scenario", "Contact"])
    return ReportTable(
        name="gait",
        title="Gait per contact model and scenario: means over traversals of the per-rollout "
        "means over feet (lunarexp.analysis.gait.gait_summary)",
        display=display,
        data=pd.DataFrame(records),
    )
