"""Bulk-insert benchmark: joint_samples rows per second through ``store_rollout``.

    python benchmarks/db_insert.py [--url URL] [--rows 1000000] [--rows-per-rollout 120000]

Without --url a fresh SQLite file in a temporary folder is used. With --url the schema
is created if needed and one run row is added. The rollouts mimic an evaluation of a
12-joint quadruped (10 000 steps x 12 joints per rollout by default). The last line
printed is a JSON object {"rows", "seconds", "rows_per_s"}; the time covers the whole
store_rollout calls (array conversion, SQL, commit), not the synthetic data generation.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
import uuid
from pathlib import Path

import numpy as np

from lunarexp.db import RunRegistry, open_db, store_rollout
from lunarexp.robot.model import JOINT_NAMES

from timing import median_iqr  # benchmarks/timing.py, beside this script

JOINTS = list(JOINT_NAMES)


def joint_arrays(steps: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Column arrays for ``steps`` x 12 joints of random plausible values."""
    n = steps * len(JOINTS)
    torque_nm = rng.normal(0.0, 5.0, n)
    qdot_rad_s = rng.normal(0.0, 3.0, n)
    return {
        "step": np.repeat(np.arange(steps), len(JOINTS)),
        "joint": np.tile(np.array(JOINTS), steps),
        "joint_kind": np.tile(np.array([j.split("_")[1] for j in JOINTS]), steps),
        "torque_nm": torque_nm,
        "qdot_rad_s": qdot_rad_s,
        "power_mech_w": torque_nm * qdot_rad_s,
        "power_loss_w": 0.1 * torque_nm**2,
    }


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", help="database URL (default: fresh SQLite file in a temp dir)")
    parser.add_argument("--rows", type=int, default=1_000_000)
    parser.add_argument("--rows-per-rollout", type=int, default=120_000)
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory(prefix="lunarexp-bench-") as tmp:
        url = args.url or f"sqlite:///{Path(tmp) / 'bench.db'}"
        engine = open_db(url)
        run = (
            RunRegistry(engine)
            .resolve(
                uuid.uuid4().hex * 2,
                {"benchmark": "db_insert"},
                "rigid",
                0,
                False,
                Path(tmp) / "art",
            )
            .run
        )
        rng = np.random.default_rng(0)
        steps_per_rollout = max(1, args.rows_per_rollout // len(JOINTS))
        batches = []
        remaining = args.rows
        while remaining > 0:
            steps = min(steps_per_rollout, -(-remaining // len(JOINTS)))
            batches.append(joint_arrays(steps, rng))
            remaining -= steps * len(JOINTS)

        rows = 0
        per_rollout = []  # rows/s of each rollout's transaction: its median is the steady rate
        start = time.perf_counter()
        for index, arrays in enumerate(batches):
            t0 = time.perf_counter()
            store_rollout(engine, {"run_id": run.id, "scenario": "bench", "index": index}, arrays)
            per_rollout.append(len(arrays["step"]) / (time.perf_counter() - t0))
            rows += len(arrays["step"])
        seconds = time.perf_counter() - start
        engine.dispose()

    median, iqr = median_iqr(per_rollout)
    result = {
        "rows": rows,
        "seconds": round(seconds, 3),
        "rows_per_s": round(rows / seconds),
        "rollout_rows_per_s": round(median),
        "rollout_rows_per_s_iqr": round(iqr),
    }
    print(
        f"{engine.url.get_backend_name()}: {rows} joint_samples rows in {seconds:.2f} s "
        f"= {rows / seconds:,.0f} rows/s ({len(batches)} rollouts)"
    )
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
