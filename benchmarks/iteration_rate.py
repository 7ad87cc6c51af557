"""Seconds per training iteration (collection + PPO update) at the scales a sweep uses, rigid
and soft side by side, under the config as it is and under ``--baseline`` (today's settings
before a change), with the bare physics of one iteration as the common unit.

Each variant (scale x contact, and its ``@base`` twin under ``--baseline``) builds its
environment and rsl-rl runner once, on ``--threads`` cores, untrained (an untrained policy
falls more and so resets more than a trained one; resets are cheap next to the physics).
Iterations run through ``Trainer.iteration`` exactly as in training (at the training
physics rate), at ``--iteration`` of the schedule (after the smoothing curriculum has
switched on), interleaved a, b, c, d, a, ... for ``--rounds`` rounds after a warm-up round,
with one more case: bare ``mujoco.batch.Batch`` stepping of the first scale's rigid model
through one iteration's substeps at ``contact.physics_hz`` (num_envs x num_steps_per_env x
physics_hz / control_hz). Printed per variant: median seconds per iteration, its collection
and update parts, the update's share, the process CPU seconds per iteration, its ratio to
its ``@base`` twin within a round (median, IQR), and per scale the pair cost (rigid + soft
seconds per iteration over the bare iteration) before and after. ``--variant
NAME=KEY=VALUE,...`` adds the first variant under config overrides (a PPO lever such as
fewer epochs); ``--breakdown`` then profiles one iteration's PPO update per variant and
prints its CPU time by kind of operation. Last line: a JSON object.

    python benchmarks/iteration_rate.py [--rounds 3] [--threads 2]
        [--variants quick:rigid,quick:soft] [--baseline physics.train_rate_fraction=1.0]
        [--variant epochs3=ppo.num_learning_epochs=3 ...] [--breakdown]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections.abc import Sequence

import lunarexp  # noqa: F401  (first: sets GOMP_SPINCOUNT before torch loads libgomp)

# isort: split
import numpy as np
from torch.profiler import ProfilerActivity, profile

from lunarexp.config import compose
from lunarexp.envs import make_env, make_training_env
from lunarexp.train.sinks import EpisodeStats
from lunarexp.train.trainer import Trainer, make_runner, set_threads

from env_step import bare_batch_s_per_substep  # benchmarks/env_step.py, beside this
from timing import interleaved, parse_variant, summary  # benchmarks/timing.py, beside this

#: Operator name prefixes -> the kind the update's breakdown reports them under.
KINDS = (
    ("matrix multiply", ("aten::mm", "aten::addmm", "aten::bmm", "aten::linear")),
    ("activation", ("aten::elu",)),
    ("mini-batch gather", ("aten::index",)),
    (
        "optimizer",
        (
            "Optimizer.",
            "aten::_foreach",
            "aten::lerp",
            "aten::addcmul",
            "aten::addcdiv",
            "aten::sqrt",
        ),
    ),
    ("gradient clip", ("aten::linalg_vector_norm",)),
)


def _kind(name: str) -> str:
    return next((kind for kind, prefixes in KINDS if name.startswith(prefixes)), "other")


def _variant(
    scale: str,
    contact: str,
    threads: int,
    report_iteration: int,
    workdir: str,
    overrides: Sequence[str] = (),
):
    cfg = compose(
        [
            f"scale={scale}",
            f"contact={contact}",
            f"runtime.sim_threads={threads}",
            f"runtime.torch_threads={threads}",
            "runtime.progress=false",
            *overrides,
        ]
    )
    iteration = int(report_iteration * int(cfg.scale.iterations) / 2000)
    trainer = Trainer(cfg, workdir, progress=False)
    env = make_training_env(cfg)
    runner = make_runner(env, cfg)
    runner.alg.train_mode()
    state = {
        "obs": env.get_observations(),
        "stats": EpisodeStats(env.num_envs),
        "parts": [],
        "runner": runner,
    }

    def one() -> None:
        set_threads(cfg)  # process-wide: each variant runs under its own count
        t_cpu = time.process_time()
        state["obs"], rec = trainer.iteration(
            env, runner.alg, state["obs"], state["stats"], iteration
        )
        state["parts"].append(
            (rec.extra["collect_s"], rec.extra["learn_s"], time.process_time() - t_cpu)
        )

    return cfg, one, state


def update_breakdown(one, alg) -> dict[str, float]:
    """Share of the self CPU time of the PPO update of one iteration ``one()``, by kind."""
    update = alg.update
    totals: dict[str, float] = {}

    def profiled():
        with profile(activities=[ProfilerActivity.CPU]) as prof:
            out = update()
        for event in prof.key_averages():
            kind = _kind(event.key)
            totals[kind] = totals.get(kind, 0.0) + event.self_cpu_time_total
        return out

    alg.update = profiled
    try:
        one()
    finally:
        alg.update = update
    whole = sum(totals.values())
    return {k: v / whole for k, v in sorted(totals.items(), key=lambda kv: -kv[1])}


def bare_iteration(scale: str, threads: int):
    """One iteration's bare physics: the rigid model of ``scale`` at ``contact.physics_hz``,
    num_envs worlds, num_steps_per_env control steps of physics_hz / control_hz substeps."""
    cfg = compose(
        [
            f"scale={scale}",
            "contact=rigid",
            f"runtime.sim_threads={threads}",
            "runtime.progress=false",
        ]
    )
    env = make_env(cfg)
    steps = int(cfg.ppo.num_steps_per_env)
    return lambda: bare_batch_s_per_substep(env, threads, steps) * steps * env.substeps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument(
        "--iteration",
        type=int,
        default=1500,
        help="schedule position at the report's 2000-iteration scale",
    )
    ap.add_argument("--variants", default="quick:rigid,quick:soft")
    ap.add_argument(
        "--baseline",
        default="physics.train_rate_fraction=1.0",
        help="KEY=VALUE[,KEY=VALUE]: today's settings, an @base twin of each variant ('' for none)",
    )
    ap.add_argument(
        "--variant",
        type=parse_variant,
        action="append",
        default=[],
        help="NAME=KEY=VALUE[,KEY=VALUE]: the first of --variants under overrides",
    )
    ap.add_argument(
        "--breakdown",
        action="store_true",
        help="profile one PPO update per variant: CPU time by kind of operation",
    )
    args = ap.parse_args()
    base = [o for o in args.baseline.split(",") if o]
    specs = [(spec, spec, []) for spec in args.variants.split(",")]
    if base:
        specs += [(f"{spec}@base", spec, base) for _, spec, _ in list(specs)]
    specs += [(name, specs[0][1], overrides) for name, overrides in args.variant]
    cases, states, sizes, breakdowns = {}, {}, {}, {}
    scales = sorted({spec.split(":")[0] for _, spec, _ in specs})
    with tempfile.TemporaryDirectory() as workdir:
        for name, spec, overrides in specs:
            scale, contact = spec.split(":")
            cfg, fn, state = _variant(
                scale,
                contact,
                args.threads,
                args.iteration,
                f"{workdir}/{name.replace('@', '_')}",
                overrides,
            )
            cases[name], states[name] = fn, state
            sizes[name] = (int(cfg.scale.num_envs), int(cfg.scale.iterations))
        bare = {f"bare:{scale}": bare_iteration(scale, args.threads) for scale in scales}
        times = interleaved({**cases, **bare}, args.rounds)
        # the timed rounds' parts, before a profiled breakdown iteration appends its own
        parts_of = {name: np.array(states[name]["parts"][-args.rounds :]) for name in cases}
        if args.breakdown:
            breakdowns = {
                name: update_breakdown(cases[name], states[name]["runner"].alg) for name in cases
            }
    out = {}
    print(
        f"{'variant':<20} {'envs':>5} {'s/it':>7} {'collect':>8} {'update':>7} "
        f"{'share':>6} {'cpu s/it':>8} {'vs @base':>13}"
    )
    for name in cases:
        t, parts = times[name], parts_of[name]
        twin = f"{name}@base" if f"{name}@base" in times else None
        ratio = summary("ratio", t / times[twin]) if twin else {"ratio": 1.0, "ratio_iqr": 0.0}
        row = {
            "num_envs": sizes[name][0],
            "iterations": sizes[name][1],
            "s_per_iteration": float(np.median(t)),
            "collect_s": float(np.median(parts[:, 0])),
            "update_s": float(np.median(parts[:, 1])),
            "update_share": float(np.median(parts[:, 1] / (parts[:, 0] + parts[:, 1]))),
            "cpu_s_per_iteration": float(np.median(parts[:, 2])),
            "over_base": ratio["ratio"],
            "over_base_iqr": ratio["ratio_iqr"],
        }
        out[name] = row
        vs = f"{ratio['ratio']:>6.2f} +-{ratio['ratio_iqr']:.2f}" if twin else ""
        print(
            f"{name:<20} {row['num_envs']:>5} {row['s_per_iteration']:>7.2f} "
            f"{row['collect_s']:>8.2f} {row['update_s']:>7.2f} {row['update_share']:>6.0%} "
            f"{row['cpu_s_per_iteration']:>8.2f} {vs:>13}"
        )
    for scale in scales:
        bare_s = times[f"bare:{scale}"]
        out[f"bare:{scale}"] = {"s_per_iteration": float(np.median(bare_s))}
        print(
            f"bare physics of one {scale} iteration (rigid, contact.physics_hz): "
            f"{np.median(bare_s):.3f} s"
        )
        for suffix, label in (("", "now"), ("@base", "baseline")):
            rigid, soft = f"{scale}:rigid{suffix}", f"{scale}:soft{suffix}"
            if rigid in times and soft in times:
                pair = summary("pair", (times[rigid] + times[soft]) / bare_s)
                out[f"pair:{scale}{suffix}"] = pair
                print(
                    f"{scale} pair ({label}): (rigid + soft s/it) / bare = "
                    f"{pair['pair']:.2f} +-{pair['pair_iqr']:.2f}"
                )
    for name, shares in breakdowns.items():
        print(f"update of {name}: " + ", ".join(f"{k} {v:.0%}" for k, v in shares.items()))
        out[name]["update_breakdown"] = shares
    print(json.dumps(out))


if __name__ == "__main__":
    main()
