"""Report query benchmark: the traversal-table queries over a synthetic record.

    python benchmarks/report_query.py [--rows 10000000] [--path /tmp/...db] [--rebuild]

Builds (or reuses) a SQLite record shaped like the report's evaluation: contacts rigid
and soft x seeds 0, 1, each with N traversals of 2500 steps (slow, 50 s at 50 Hz) and N
of 1250 steps (fast, 25 s) x 12 joints, N chosen so that joint_samples holds about
``--rows`` rows; no foot samples (the gait table is not timed). Then times, twice
(the second run reads a warm page cache):

- ``rollouts``, ``traversal_partials``, ``power_partials``: the three SQL queries
  behind the traversal tables (the last reads rollout_moments, the per-rollout moments
  ``store_rollout`` writes; a schema-1 file is migrated first, which makes that one pass
  over joint_samples);
- ``tables``: building every table but the gait table from their results;
- ``filtered``: the three queries with ``--where "scenario = 'slow' AND seed = 0"``.

The last line printed is JSON: {"rows", "build_s", "build_rows_per_s", "runs": [{...}]}.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from sqlalchemy import func, insert, select

from lunarexp.db import JointSample, Run, open_db, store_rollout
from lunarexp.report import build_report, parse_filter
from lunarexp.report.queries import rollout_power_partials, select_rollouts, traversal_partials
from lunarexp.robot.model import JOINT_KINDS, JOINT_NAMES

SCENARIO_STEPS = {"slow": 2500, "fast": 1250}
RUNS = [("rigid", 0), ("rigid", 1), ("soft", 0), ("soft", 1)]


def joint_arrays(steps: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """``steps`` x 12 joints of values on the report's scale (|torque| ~ 0.5 N m)."""
    n = steps * len(JOINT_NAMES)
    torque_nm = rng.normal(0.0, 0.8, n)
    qdot_rad_s = rng.normal(0.0, 1.0, n)
    return {
        "step": np.repeat(np.arange(steps), len(JOINT_NAMES)),
        "joint": np.tile(np.array(JOINT_NAMES, dtype=object), steps),
        "joint_kind": np.tile(np.array(JOINT_KINDS * 4, dtype=object), steps),
        "torque_nm": torque_nm,
        "qdot_rad_s": qdot_rad_s,
        "power_mech_w": np.maximum(torque_nm * qdot_rad_s, 0.0),
        "power_loss_w": 0.7 * torque_nm**2,
    }


def build(path: Path, rows: int) -> tuple[int, float]:
    """Write the synthetic record; returns (joint rows, seconds)."""
    engine = open_db(f"sqlite:///{path}")
    rows_per_pair = sum(SCENARIO_STEPS.values()) * len(JOINT_NAMES)
    per_run = max(1, round(rows / (len(RUNS) * rows_per_pair)))
    rng = np.random.default_rng(0)
    templates = {
        s: [joint_arrays(steps, rng) for _ in range(4)] for s, steps in SCENARIO_STEPS.items()
    }
    start = time.perf_counter()
    for contact, seed in RUNS:
        with engine.begin() as conn:
            run_id = conn.execute(
                insert(Run.__table__).returning(Run.__table__.c.id),
                [
                    {
                        "config_hash": f"bench-{contact}-{seed}",
                        "contact": contact,
                        "seed": seed,
                        "status": "completed",
                        "config": {"benchmark": "report_query"},
                    }
                ],
            ).scalar_one()
        for scenario, steps in SCENARIO_STEPS.items():
            for index in range(per_run):
                row = {
                    "run_id": run_id,
                    "scenario": scenario,
                    "index": index,
                    "eval_seed": seed,
                    "dt_s": 0.02,
                    "duration_s": steps * 0.02,
                    "distance_m": rng.normal(10, 0.3),
                    "total_energy_j": rng.normal(400 if scenario == "slow" else 270, 13),
                    "mech_energy_j": 110.0,
                    "mcot": rng.normal(0.48, 0.02),
                    "tracking_error": rng.uniform(0, 0.1),
                    "net_tracking_error": 0.05,
                    "fell": False,
                }
                # A few templates reused: the data's values do not change the query's cost.
                store_rollout(engine, row, templates[scenario][index % 4])
    seconds = time.perf_counter() - start
    engine.dispose()
    return per_run * len(RUNS) * rows_per_pair, seconds


def count_rows(path: Path) -> int:
    engine = open_db(f"sqlite:///{path}")
    with engine.connect() as conn:
        n = conn.execute(select(func.count()).select_from(JointSample.__table__)).scalar_one()
    engine.dispose()
    return n


def timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def time_queries(engine, where: str | None) -> dict[str, float]:
    flt = parse_filter(where)
    with engine.connect() as conn:
        _, t_rollouts = timed(lambda: select_rollouts(conn, flt))
        _, t_traversal = timed(lambda: traversal_partials(conn, flt))
        _, t_power = timed(lambda: rollout_power_partials(conn, flt))
    return {
        "rollouts_s": t_rollouts,
        "traversal_partials_s": t_traversal,
        "power_partials_s": t_power,
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=10_000_000, help="joint_samples rows, about")
    parser.add_argument(
        "--path", type=Path, help="SQLite file (default /tmp/lunarexp-report-bench-<rows>.db)"
    )
    parser.add_argument("--rebuild", action="store_true", help="rebuild even if the file exists")
    args = parser.parse_args(argv)
    path = args.path or Path(f"/tmp/lunarexp-report-bench-{args.rows}.db")

    build_s = None
    if args.rebuild or not path.exists():
        for suffix in ("", "-wal", "-shm"):
            Path(f"{path}{suffix}").unlink(missing_ok=True)
        rows, build_s = build(path, args.rows)
        print(f"built {rows} joint rows in {build_s:.1f} s ({rows / build_s:.0f} rows/s) -> {path}")
    rows = count_rows(path)
    print(f"{path}: {rows} joint_samples rows")

    engine = open_db(f"sqlite:///{path}")
    runs = []
    for attempt in (1, 2):
        timings = time_queries(engine, None)
        queries_s = sum(timings.values())
        _, tables_s = timed(lambda: build_report(engine, gait=False))
        filtered = time_queries(engine, "scenario = 'slow' AND seed = 0")
        result = {
            "attempt": attempt,
            **timings,
            "queries_s": queries_s,
            "report_s": tables_s,
            "filtered_queries_s": sum(filtered.values()),
        }
        runs.append(result)
        print(
            f"attempt {attempt}: "
            + ", ".join(f"{k} {v:.2f}" for k, v in result.items() if k != "attempt")
        )
    engine.dispose()
    summary = {
        "rows": rows,
        "build_s": build_s,
        "build_rows_per_s": rows / build_s if build_s else None,
        "runs": runs,
    }
    print(json.dumps(summary))
    return summary


if __name__ == "__main__":
    main()
