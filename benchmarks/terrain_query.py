"""Time Terrain.height_and_normal, the per-substep ground query of the RFT contact.

Default perlin terrain of the config (24 m, 0.1 m cells, 241 x 241), points uniform over the
field (cache-unfriendly on purpose: feet of different envs sit in different tiles). Prints a
table of microseconds per call and per 1000 points (medians over interleaved rounds, with
interquartile ranges), then a final JSON line.

    python benchmarks/terrain_query.py [--points 256 1024 4096] [--repeats 400] [--rounds 9]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from lunarexp.config.schema import TerrainConfig, TerrainKind
from lunarexp.terrain import Terrain

from timing import interleaved, median_iqr  # benchmarks/timing.py, beside this script


def time_call(fn, repeats: int, rounds: int) -> tuple[float, float]:
    """(median, interquartile range) over rounds of the mean wall time of fn(), seconds."""

    def one_round():
        start = time.perf_counter()
        for _ in range(repeats):
            fn()
        return (time.perf_counter() - start) / repeats

    return median_iqr(interleaved({"call": one_round}, rounds=rounds)["call"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, nargs="+", default=[256, 1024, 4096])
    parser.add_argument("--repeats", type=int, default=400, help="calls per round")
    parser.add_argument("--rounds", type=int, default=9)
    args = parser.parse_args()

    terrain = Terrain.from_config(TerrainConfig(kind=TerrainKind.perlin), seed=0, rows=10, cols=10)
    rng = np.random.default_rng(0)
    results = []
    print(f"{'points':>8} {'us/call':>10} {'us/1000 pts':>12}")
    for n in args.points:
        x = rng.uniform(-12.0, 12.0, n)
        y = rng.uniform(-12.0, 12.0, n)
        # time_call calls the lambda now, inside this iteration: no late binding
        seconds, iqr_s = time_call(
            lambda: terrain.height_and_normal(x, y, 0.5),  # noqa: B023
            args.repeats,
            args.rounds,
        )
        per_call_us = seconds * 1e6
        results.append(
            {
                "points": n,
                "us_per_call": per_call_us,
                "us_per_call_iqr": iqr_s * 1e6,
                "us_per_1000": per_call_us * 1000 / n,
            }
        )
        print(f"{n:>8} {per_call_us:>10.1f} {per_call_us * 1000 / n:>12.1f}")
    print(json.dumps({"benchmark": "terrain_query", "results": results}))


if __name__ == "__main__":
    main()
