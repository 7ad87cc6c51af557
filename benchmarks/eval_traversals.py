"""Wall time of an evaluation: N traversals per scenario, simulated and stored.

Uses an untrained policy (the cost does not depend on the weights, only on falls: a
fallen traversal stops recording, so pass --no-falls to count every step). Prints the
time per scenario split into simulation and database writes; the last line is JSON.

    python benchmarks/eval_traversals.py [--contact soft] [--traversals 100] [--duration-scale 1]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from lunarexp.config import compose
from lunarexp.db import open_db, store_rollout
from lunarexp.envs import make_env
from lunarexp.evaluate import traversals as tv
from lunarexp.train.trainer import make_runner


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--contact", default="soft")
    ap.add_argument("--traversals", type=int, default=100)
    ap.add_argument("--duration-scale", type=float, default=1.0)
    ap.add_argument("--url", default=None, help="database URL (default: a temporary SQLite file)")
    args = ap.parse_args()

    cfg = compose([f"contact={args.contact}", f"scale.eval_traversals={args.traversals}",
                   f"scale.eval_duration_scale={args.duration_scale}", "runtime.progress=false"])
    url = args.url or f"sqlite:///{Path(tempfile.mkdtemp()) / 'eval_bench.db'}"
    engine = open_db(url)
    env = make_env(cfg, num_envs=1)
    policy = make_runner(env, cfg).get_inference_policy()
    mass = env.total_mass_kg

    # Time the simulation and the writes separately by wrapping the two stages.
    timings = {"simulate_s": 0.0, "store_s": 0.0, "steps": 0, "rows": 0}
    run_scenario, store = tv.run_scenario, store_rollout

    def timed_run(*a, **k):
        t0 = time.perf_counter()
        trace = run_scenario(*a, **k)
        timings["simulate_s"] += time.perf_counter() - t0
        timings["steps"] += int(trace.length.sum())
        return trace

    def timed_store(engine_, row, joints, feet):
        t0 = time.perf_counter()
        rid = store(engine_, row, joints, feet)
        timings["store_s"] += time.perf_counter() - t0
        timings["rows"] += len(joints["step"]) + (len(feet["step"]) if feet else 0)
        return rid

    tv.run_scenario, tv.store_rollout = timed_run, timed_store
    from sqlalchemy import insert

    from lunarexp.db import Run

    with engine.begin() as conn:
        run_id = conn.execute(insert(Run).returning(Run.id), [{
            "config_hash": "benchmark", "contact": args.contact, "seed": 0, "status": "running",
            "config": {}}]).scalar_one()
    t0 = time.perf_counter()
    tv.evaluate_run(cfg, policy, engine, run_id, mass, progress=False)
    wall = time.perf_counter() - t0
    with open("/proc/loadavg") as f:
        load = f.read().split()[0]
    print(f"{args.contact}: {args.traversals} traversals x {len(cfg.eval.scenarios)} scenarios, "
          f"{timings['steps']} traversal-steps recorded")
    print(f"  simulate {timings['simulate_s']:.1f} s, store {timings['store_s']:.1f} s "
          f"({timings['rows'] / max(timings['store_s'], 1e-9):.0f} rows/s), wall {wall:.1f} s, "
          f"load {load}")
    print(json.dumps({"contact": args.contact, "traversals": args.traversals,
                      "wall_s": round(wall, 2), "simulate_s": round(timings["simulate_s"], 2),
                      "store_s": round(timings["store_s"], 2), "traversal_steps": timings["steps"],
                      "rows": timings["rows"], "loadavg": load}))


if __name__ == "__main__":
    main()
