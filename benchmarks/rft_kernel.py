"""Time the batched RFT kernel against the numpy reference.

N envs x 4 feet x 688-face hemisphere (R = 3 cm), every foot at the depth where ~15 % of
its face centroids are below the soil (a standing foot), with small random velocities,
slopes up to 20 degrees and the report's zeta. Kernel and reference run interleaved for
several rounds after a warm-up; times and the speed-up are medians over the rounds, with
interquartile ranges (``*_iqr``). Prints a table and a final JSON line.

    python benchmarks/rft_kernel.py [--envs 64 256] [--rounds 9]
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np

from lunarexp.contact.foot_mesh import mesh_faces
from lunarexp.contact.rft import (
    hemisphere_foot,
    rft_foot_wrenches,
    rft_foot_wrenches_numpy,
    rotmat_from_quat_wxyz,
)

from timing import interleaved, median_iqr  # benchmarks/timing.py, beside this script

RADIUS_M = 0.03
SUBMERGED_SHARE = 0.15


def standing_state(n_feet: int, centroid_b, rng):
    """Feet upright, lowest point at the depth that submerges SUBMERGED_SHARE of faces."""
    heights = np.sort(centroid_b[:, 2])
    depth_m = heights[int(SUBMERGED_SHARE * len(heights))] - heights[0]
    tilt = np.deg2rad(rng.uniform(0, 20, n_feet))
    azimuth = rng.uniform(0, 2 * np.pi, n_feet)
    normal = np.column_stack(
        [np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), np.cos(tilt)]
    )
    point = np.zeros((n_feet, 3))
    # Foot origin on the soil normal through the soil point, lowest face centroid depth_m down.
    pos = normal * (-heights[0] - depth_m)
    yaw = rng.uniform(0, 2 * np.pi, n_feet)
    rot = rotmat_from_quat_wxyz(
        np.column_stack([np.cos(yaw / 2), np.zeros((n_feet, 2)), np.sin(yaw / 2)])
    )
    linvel = rng.normal(size=(n_feet, 3)) * 0.05
    angvel = rng.normal(size=(n_feet, 3)) * 0.5
    zeta = np.full(n_feet, 2.15e7)
    return (pos, rot, linvel, angvel, point, normal, zeta), depth_m


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, nargs="+", default=[64, 256])
    parser.add_argument(
        "--rounds",
        type=int,
        default=9,
        help="interleaved rounds (kernel, numpy reference) after a warm-up",
    )
    args = parser.parse_args()
    faces = mesh_faces(hemisphere_foot(RADIUS_M))
    rng = np.random.default_rng(0)
    rows = []
    kernel_calls = 10
    for n_envs in args.envs:
        state, depth_m = standing_state(4 * n_envs, faces[0], rng)
        outs = (np.empty((4 * n_envs, 3)), np.empty((4 * n_envs, 3)), np.empty(4 * n_envs))

        # state and outs bound as defaults: each case keeps this iteration's arrays.
        def kernel(state=state, outs=outs):
            t0 = time.perf_counter()
            for _ in range(kernel_calls):
                rft_foot_wrenches(
                    *faces, *state, force_out=outs[0], torque_out=outs[1], depth_out=outs[2]
                )
            return (time.perf_counter() - t0) / kernel_calls

        def reference(state=state) -> None:
            rft_foot_wrenches_numpy(*faces, *state)

        t = interleaved({"kernel": kernel, "numpy": reference}, rounds=args.rounds)
        kernel_ms, kernel_iqr = median_iqr(1e3 * t["kernel"])
        numpy_ms, _ = median_iqr(1e3 * t["numpy"])
        speedup, speedup_iqr = median_iqr(t["numpy"] / t["kernel"])
        got = rft_foot_wrenches(*faces, *state)
        ref = rft_foot_wrenches_numpy(*faces, *state)
        err = max(float(np.max(np.abs(g - r))) for g, r in zip(got, ref, strict=True))
        rows.append(
            {
                "envs": n_envs,
                "feet": 4 * n_envs,
                "faces": len(faces[2]),
                "depth_mm": round(1e3 * depth_m, 2),
                "kernel_ms": round(kernel_ms, 3),
                "kernel_ms_iqr": round(kernel_iqr, 3),
                "numpy_ms": round(numpy_ms, 2),
                "speedup": round(speedup, 1),
                "speedup_iqr": round(speedup_iqr, 1),
                "max_abs_diff": err,
            }
        )
    print(
        f"numba threads: {numba.get_num_threads()}  (medians of {args.rounds} interleaved rounds)"
    )
    print(
        f"{'envs':>5} {'feet':>5} {'depth mm':>8} {'kernel ms':>10} {'numpy ms':>9} "
        f"{'speedup':>8} {'max |diff|':>11}"
    )
    for r in rows:
        print(
            f"{r['envs']:>5} {r['feet']:>5} {r['depth_mm']:>8} {r['kernel_ms']:>10} "
            f"{r['numpy_ms']:>9} {r['speedup']:>8} {r['max_abs_diff']:>11.2e}"
        )
    print(
        json.dumps({"benchmark": "rft_kernel", "threads": numba.get_num_threads(), "results": rows})
    )


if __name__ == "__main__":
    main()
