"""Seconds per training iteration (collection + PPO update) at the scales a sweep uses, rigid
and soft side by side: what the README's estimate of a ``paper`` sweep multiplies by the
iteration counts.

Each variant (scale x contact) builds its environment and rsl-rl runner once, on
``--threads`` cores, untrained (an untrained policy falls more and so resets more than a
trained one; resets are cheap next to the physics). Iterations run through
``Trainer.iteration`` exactly as in training, at ``--iteration`` of the schedule (after the
smoothing curriculum has switched on), interleaved a, b, c, d, a, ... for ``--rounds``
rounds after a warm-up round. Printed per variant: median seconds per iteration, its
collection and update parts, the process CPU seconds per iteration, and each variant's
ratio to the first within a round (median, IQR). ``--variant NAME=KEY=VALUE,...`` adds
the first variant under config overrides (a PPO lever such as fewer epochs, or
``runtime.torch_threads=1``); ``--breakdown`` then profiles one iteration's PPO update per
variant and prints its CPU time by kind of operation. Last line: a JSON object.

    python benchmarks/iteration_rate.py [--rounds 3] [--threads 2]
        [--variants quick:rigid,quick:soft,paper:rigid,paper:soft]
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
from lunarexp.envs import make_env
from lunarexp.train.sinks import EpisodeStats
from lunarexp.train.trainer import Trainer, make_runner, set_threads

from timing import interleaved, parse_variant, summary  # benchmarks/timing.py, beside this

#: Operator name prefixes -> the kind the update's breakdown reports them under.
KINDS = (
    ("matrix multiply", ("aten::mm", "aten::addmm", "aten::bmm", "aten::linear")),
    ("activation", ("aten::elu",)),
    ("mini-batch gather", ("aten::index",)),
    ("optimizer", ("Optimizer.", "aten::_foreach", "aten::lerp", "aten::addcmul",
                   "aten::addcdiv", "aten::sqrt")),
    ("gradient clip", ("aten::linalg_vector_norm",)),
)


def _kind(name: str) -> str:
    return next((kind for kind, prefixes in KINDS if name.startswith(prefixes)), "other")


def _variant(scale: str, contact: str, threads: int, report_iteration: int, workdir: str,
             overrides: Sequence[str] = ()):
    cfg = compose([f"scale={scale}", f"contact={contact}", f"runtime.sim_threads={threads}",
                   f"runtime.torch_threads={threads}", "runtime.progress=false", *overrides])
    iteration = int(report_iteration * int(cfg.scale.iterations) / 2000)
    trainer = Trainer(cfg, workdir, progress=False)
    env = make_env(cfg)
    runner = make_runner(env, cfg)
    runner.alg.train_mode()
    state = {"obs": env.get_observations(), "stats": EpisodeStats(env.num_envs), "parts": [],
             "runner": runner}

    def one() -> None:
        set_threads(cfg)   # process-wide: each variant runs under its own count
        t_cpu = time.process_time()
        state["obs"], rec = trainer.iteration(env, runner.alg, state["obs"], state["stats"],
                                              iteration)
        state["parts"].append((rec.extra["collect_s"], rec.extra["learn_s"],
                               time.process_time() - t_cpu))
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--iteration", type=int, default=1500,
                    help="schedule position at the report's 2000-iteration scale")
    ap.add_argument("--variants", default="quick:rigid,quick:soft,paper:rigid,paper:soft")
    ap.add_argument("--variant", type=parse_variant, action="append", default=[],
                    help="NAME=KEY=VALUE[,KEY=VALUE]: the first of --variants under overrides")
    ap.add_argument("--breakdown", action="store_true",
                    help="profile one PPO update per variant: CPU time by kind of operation")
    args = ap.parse_args()
    specs = [(spec, spec, []) for spec in args.variants.split(",")]
    specs += [(name, specs[0][1], overrides) for name, overrides in args.variant]
    cases, states, sizes, breakdowns = {}, {}, {}, {}
    with tempfile.TemporaryDirectory() as workdir:
        for name, spec, overrides in specs:
            scale, contact = spec.split(":")
            cfg, fn, state = _variant(scale, contact, args.threads, args.iteration,
                                      f"{workdir}/{name}", overrides)
            cases[name], states[name] = fn, state
            sizes[name] = (int(cfg.scale.num_envs), int(cfg.scale.iterations))
        times = interleaved(cases, args.rounds)
        # the timed rounds' parts, before a profiled breakdown iteration appends its own
        parts_of = {name: np.array(states[name]["parts"][-args.rounds:]) for name in cases}
        if args.breakdown:
            breakdowns = {name: update_breakdown(cases[name], states[name]["runner"].alg)
                          for name in cases}
    first = next(iter(times))
    out = {}
    print(f"{'variant':<14} {'envs':>5} {'s/it':>7} {'collect':>8} {'update':>7} "
          f"{'share':>6} {'cpu s/it':>8} {'vs ' + first:>12}")
    for name, t in times.items():
        parts = parts_of[name]
        ratio = summary("ratio", t / times[first])
        row = {"num_envs": sizes[name][0], "iterations": sizes[name][1],
               "s_per_iteration": float(np.median(t)),
               "collect_s": float(np.median(parts[:, 0])),
               "update_s": float(np.median(parts[:, 1])),
               "update_share": float(np.median(parts[:, 1] / (parts[:, 0] + parts[:, 1]))),
               "cpu_s_per_iteration": float(np.median(parts[:, 2])),
               f"over_{first}": ratio["ratio"], f"over_{first}_iqr": ratio["ratio_iqr"]}
        out[name] = row
        print(f"{name:<14} {row['num_envs']:>5} {row['s_per_iteration']:>7.2f} "
              f"{row['collect_s']:>8.2f} {row['update_s']:>7.2f} {row['update_share']:>6.0%} "
              f"{row['cpu_s_per_iteration']:>8.2f} "
              f"{ratio['ratio']:>7.2f} +-{ratio['ratio_iqr']:.2f}")
    for name, shares in breakdowns.items():
        print(f"update of {name}: " + ", ".join(f"{k} {v:.0%}" for k, v in shares.items()))
        out[name]["update_breakdown"] = shares
    print(json.dumps(out))


if __name__ == "__main__":
    main()
