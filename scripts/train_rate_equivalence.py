"""Are policies trained at a lower physics rate as good at the report's rates?

Reads one database holding, per seed and contact, a run trained at
``physics.train_rate_fraction`` 1.0 and one at a lower fraction (``runs.train_physics_hz``
tells them apart), each with its home evaluation at the report's rates. Prints, per contact,
speed and metric: each seed's value under both training rates, the paired difference
(lower minus full rate) with its 95 % t interval over seeds, and the full-rate policies'
seed-to-seed standard deviation, the spread the difference is judged against
(docs/speed.md, "Training physics rate").

    python scripts/train_rate_equivalence.py --db sqlite:///results/rate/rate.db
"""

from __future__ import annotations

import argparse
import math

import pandas as pd
from sqlalchemy import text

from lunarexp.db import open_db
from lunarexp.report.tables.stats import paired_interval
from lunarexp.study.effects import read_cell_values

METRICS = {
    "net_tracking_error": "net tracking error",
    "mcot": "MCOT",
    "duty_factor": "duty factor",
    "distance_m": "distance, m",
    "total_energy_no_elec_j": "energy without P_elec, J",
}


def home_cells(conn) -> pd.DataFrame:
    """One row per completed home evaluation: contact, seed, training rate, evaluation id."""
    sql = text(
        "SELECT r.contact, r.seed, r.train_physics_hz, e.id AS evaluation_id "
        "FROM evaluations e JOIN runs r ON r.id = e.policy_run_id "
        "WHERE e.home AND e.status = 'completed' AND r.status = 'completed'"
    )
    return pd.read_sql(sql, conn)


def falls(conn) -> pd.DataFrame:
    """Falls and traversals per home evaluation and scenario."""
    sql = text(
        "SELECT ro.evaluation_id, ro.scenario AS speed, SUM(CASE WHEN ro.fell THEN 1 ELSE 0 END)"
        " AS fell, COUNT(*) AS n FROM rollouts ro GROUP BY ro.evaluation_id, ro.scenario"
    )
    return pd.read_sql(sql, conn)


def _seeds(values: pd.Series, seeds: list[int]) -> str:
    return " / ".join(f"{values[s]:.3f}" if s in values.index else "-" for s in seeds)


def main() -> None:
    """Print the falls and the paired table of one database (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", required=True, help="database URL")
    args = parser.parse_args()
    engine = open_db(args.db)
    with engine.connect() as conn:
        cells = home_cells(conn)
        if cells.empty:
            raise SystemExit(f"train_rate_equivalence: no completed home evaluation in {args.db}")
        full_hz = cells.groupby("contact")["train_physics_hz"].transform("max")
        cells["arm"] = cells["contact"] + (cells["train_physics_hz"] < full_hz).map(
            {True: ":low", False: ":full"}
        )
        cells["ground"] = cells["contact"]
        values = read_cell_values(conn, cells[["arm", "seed", "ground", "evaluation_id"]])
        fell = falls(conn).merge(cells, on="evaluation_id")
    rates = cells.groupby("arm")["train_physics_hz"].first()
    print("training rates (Hz):", ", ".join(f"{a} {hz:g}" for a, hz in rates.items()))
    for (contact, speed), f in fell.groupby(["contact", "speed"]):
        parts = [
            f"{a.split(':')[1]} {int(g.fell.sum())}/{int(g.n.sum())}" for a, g in f.groupby("arm")
        ]
        print(f"falls {contact} {speed}: " + ", ".join(parts))
    print()
    print(
        "| contact | speed | metric | full rate, seeds 0 / 1 / 2 | lower rate | lower - full "
        "[95 % paired] | full-rate seed sd | within sd |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for contact in sorted(cells["contact"].unique()):
        for speed in sorted(values["speed"].unique()):
            for metric, label in METRICS.items():
                sel = values[(values.ground == contact) & (values.speed == speed)]
                sel = sel[sel.metric == metric].set_index(["arm", "seed"])["value"]
                full = sel.get(f"{contact}:full", pd.Series(dtype=float))
                low = sel.get(f"{contact}:low", pd.Series(dtype=float))
                seeds = sorted(set(full.index) | set(low.index))
                paired = sorted(set(full.index) & set(low.index))
                if not seeds:
                    continue
                a = low.loc[paired].to_numpy(float)
                b = full.loc[paired].to_numpy(float)
                ci = paired_interval(a, b)
                diff = float((a - b).mean()) if paired else math.nan
                sd = float(full.std(ddof=1)) if len(full) > 1 else math.nan
                within = "yes" if abs(diff) <= sd else ("no" if sd == sd else "-")
                interval = f" [{ci.low:+.3f}, {ci.high:+.3f}]" if ci is not None else ""
                print(
                    f"| {contact} | {speed} | {label} | {_seeds(full, seeds)} | "
                    f"{_seeds(low, seeds)} | {diff:+.3f}{interval} (n={len(paired)}) | "
                    f"{sd:.3f} | {within} |"
                )


if __name__ == "__main__":
    main()
