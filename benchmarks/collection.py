"""Rigid training collection: control steps per second of ``QuadrupedEnv.step`` driven by a
policy, for physics variants (``physics.*`` and other config overrides) side by side.

Each variant is its own environment of ``--num-envs`` robots on ``--threads`` MuJoCo
threads, on the training terrain (the Perlin heightfield) at ``--difficulty`` (0: the
flat heightfield training starts on). Actions are sampled from the stochastic actor of
``--scale``'s networks (rsl-rl's, untrained, as early in training; ``--checkpoint`` loads
a trained one), with its Gaussian exploration noise. Only ``env.step`` is timed; the
actor's time per step is printed beside it. The variants run interleaved (a, b, c, a, b,
c, ...) for ``--rounds`` rounds after a warm-up round; each variant's rate relative to the
first one is taken within a round and reported as the median over rounds with its
interquartile range (``*_iqr``). Beside the wall-clock rate, the process's CPU time per
step gives ``cpu_steps_per_s`` = N x threads / CPU seconds per step, the rate of
``--threads`` cores that are the process's alone and scale perfectly: on a machine shared
with other work the wall clock counts their time too, the CPU time much less so. Prints a
table, then as the last line a JSON object.

    python benchmarks/collection.py [--num-envs 256] [--threads 2] [--steps 24] [--rounds 7]
        [--variant NAME=KEY=VALUE,KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import time

import lunarexp  # noqa: F401  (first: sets GOMP_SPINCOUNT before torch loads libgomp)

# isort: split
import numpy as np
import torch

from lunarexp.config import compose
from lunarexp.envs import make_env
from lunarexp.train.checkpoints import load_checkpoint
from lunarexp.train.trainer import make_runner

from timing import interleaved, parse_variant, summary  # benchmarks/timing.py, beside this

#: name -> overrides. The first is the reference the others are compared with.
DEFAULT_VARIANTS: dict[str, list[str]] = {
    "report": ["physics=report"],
    "feet": ["physics=report", "physics.collide=feet"],
    "pgs10": ["physics=report", "physics.solver=pgs", "physics.iterations=10"],
    "cg10": [
        "physics=report",
        "physics.solver=cg",
        "physics.iterations=10",
        "physics.ls_iterations=10",
    ],
    "feet_pgs10": [
        "physics=report",
        "physics.collide=feet",
        "physics.solver=pgs",
        "physics.iterations=10",
    ],
    "feet_newton5": [
        "physics=report",
        "physics.collide=feet",
        "physics.iterations=5",
        "physics.ls_iterations=10",
    ],
    "fast": ["physics=fast"],
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--num-envs", type=int, default=256)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=24, help="control steps per variant and round")
    ap.add_argument("--rounds", type=int, default=7, help="interleaved rounds after a warm-up")
    ap.add_argument("--difficulty", type=float, default=0.0, help="terrain difficulty, 0..1")
    ap.add_argument("--scale", default="quick", help="scale preset of the actor's networks")
    ap.add_argument("--checkpoint", default=None, help="rsl-rl checkpoint of that actor")
    ap.add_argument(
        "--variant",
        action="append",
        type=parse_variant,
        default=None,
        help="NAME=KEY=VALUE,... (repeatable; default: a built-in set)",
    )
    args = ap.parse_args()
    variants = dict(args.variant) if args.variant else DEFAULT_VARIANTS
    torch.set_num_threads(1)
    common = [
        f"scale={args.scale}",
        f"runtime.sim_threads={args.threads}",
        "contact=rigid",
        "terrain=perlin_gentle",
    ]

    envs, actors, actor_s, cpu_s = {}, {}, {}, {}
    for name, overrides in variants.items():
        cfg = compose(common + overrides)
        env = make_env(cfg, num_envs=args.num_envs, seed=0, terrain_difficulty=args.difficulty)
        torch.manual_seed(0)  # the same initial actor weights for every variant
        runner = make_runner(env, cfg)
        if args.checkpoint:
            load_checkpoint(runner, args.checkpoint)
        envs[name], actors[name], actor_s[name], cpu_s[name] = env, runner.alg.actor, [], []
        env.obs = env.get_observations()

    def case(name: str):
        env, actor = envs[name], actors[name]

        def run() -> float:
            step_s = cpu = 0.0
            for _ in range(args.steps):
                t0 = time.perf_counter()
                with torch.inference_mode():
                    actions = actor(env.obs, stochastic_output=True)
                t1, c1 = time.perf_counter(), time.process_time()
                env.obs, _, _, _ = env.step(actions)
                step_s += time.perf_counter() - t1
                cpu += time.process_time() - c1
                actor_s[name].append(t1 - t0)
            cpu_s[name].append(cpu / args.steps)
            return step_s / args.steps

        return run

    t = interleaved({name: case(name) for name in variants}, rounds=args.rounds, warmup_rounds=1)
    n = args.num_envs
    ref = next(iter(variants))
    print(
        f"N={n} threads={args.threads} difficulty={args.difficulty} rounds={args.rounds} "
        f"steps={args.steps}; medians over rounds"
    )
    print(
        f"{'variant':16s} {'control steps/s':>16s} {'vs ' + ref:>10s} "
        f"{'cpu steps/s':>12s} {'cpu vs ' + ref:>14s} {'actor ms/step':>14s}"
    )
    out: dict[str, float] = {}
    cpu = {name: np.asarray(cpu_s[name][1:]) for name in variants}  # warm-up round dropped
    for name in variants:
        rate, ratio = n / t[name], t[ref] / t[name]
        cpu_rate, cpu_ratio = n * args.threads / cpu[name], cpu[ref] / cpu[name]
        print(
            f"{name:16s} {np.median(rate):16,.0f} {np.median(ratio):10.3f} "
            f"{np.median(cpu_rate):12,.0f} {np.median(cpu_ratio):14.3f} "
            f"{1e3 * np.median(actor_s[name]):14.2f}"
        )
        out.update(summary(f"{name}_steps_per_s", rate, 0))
        out.update(summary(f"{name}_vs_{ref}", ratio, 3))
        out.update(summary(f"{name}_cpu_steps_per_s", cpu_rate, 0))
        out.update(summary(f"{name}_cpu_vs_{ref}", cpu_ratio, 3))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
