"""The PPO update's cost next to the rollout it learns from, and where its time goes: what
bounds the update's share of a training iteration on CPU.

One rigid environment of ``--scale`` (256 robots for quick) on ``--threads`` MuJoCo
threads collects one rollout per variant with rsl-rl's untrained actor; each variant
(``ppo.*`` overrides, e.g. fewer epochs or mini-batches) then runs ``PPO.update`` on its
stored rollout again and again (rsl-rl's ``clear`` only rewinds the write cursor, so the
data stay). Cases run interleaved (a, b, c, a, ...) for ``--rounds`` rounds after a warm-up:
the collection of one rollout (``num_steps_per_env`` steps of actor + ``env.step``) and
each variant's update, at each torch thread count of ``--torch-threads``. Printed: seconds
per update and its share of collection + update, each variant's ratio to the first within
a round (median, IQR), then one profiled update per variant at the largest thread count,
its CPU time grouped by kind of operation. Last line: a JSON object.

    python benchmarks/ppo_update.py [--rounds 5] [--threads 2] [--torch-threads 1,2]
        [--variant epochs3=ppo.num_learning_epochs=3 ...]
"""

from __future__ import annotations

import argparse
import json
import tempfile
from collections import defaultdict

import lunarexp  # noqa: F401  (first: sets OMP_WAIT_POLICY before torch loads libgomp)

# isort: split
import numpy as np
import torch
from torch.profiler import ProfilerActivity, profile

from lunarexp.config import compose
from lunarexp.envs import make_env
from lunarexp.train.sinks import EpisodeStats
from lunarexp.train.trainer import Trainer, make_runner

from timing import interleaved, parse_variant, summary  # benchmarks/timing.py, beside this

#: Operator name fragments -> the kind the breakdown reports them under (first match wins).
KINDS = (
    ("matrix multiply", ("aten::mm", "aten::addmm", "aten::bmm", "aten::linear")),
    ("activation", ("aten::elu",)),
    ("mini-batch gather", ("aten::index",)),
    ("optimizer", ("Optimizer.", "aten::_foreach", "aten::lerp", "aten::addcmul",
                   "aten::addcdiv", "aten::sqrt")),
    ("gradient clip", ("aten::linalg_vector_norm", "aten::clamp")),
)


def _kind(name: str) -> str:
    for kind, fragments in KINDS:
        if any(name.startswith(f) for f in fragments):
            return kind
    return "other"


def breakdown(update) -> dict[str, float]:
    """Share of one update's self CPU time per kind of operation (sums to 1)."""
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        update()
    totals: dict[str, float] = defaultdict(float)
    for event in prof.key_averages():
        totals[_kind(event.key)] += event.self_cpu_time_total
    whole = sum(totals.values())
    return {k: v / whole for k, v in sorted(totals.items(), key=lambda kv: -kv[1])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scale", default="quick")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2, help="MuJoCo threads of the collection")
    ap.add_argument("--torch-threads", default="1,2", help="comma-separated torch thread counts")
    ap.add_argument("--variant", type=parse_variant, action="append", default=[],
                    help="NAME=KEY=VALUE[,KEY=VALUE]: PPO overrides beside the preset's")
    args = ap.parse_args()
    threads = [int(t) for t in args.torch_threads.split(",")]
    base = [f"scale={args.scale}", "contact=rigid", f"runtime.sim_threads={args.threads}",
            "runtime.progress=false"]
    variants = [(args.scale, [])] + args.variant
    with tempfile.TemporaryDirectory() as workdir:
        env = make_env(compose(base))
        obs = env.get_observations()
        algs, trainers = {}, {}
        for name, overrides in variants:
            cfg = compose(base + overrides)
            trainers[name] = Trainer(cfg, f"{workdir}/{name}", progress=False)
            runner = make_runner(env, cfg)
            runner.alg.train_mode()
            # one full iteration fills the storage (and returns) the update then reuses
            obs, _ = trainers[name].iteration(env, runner.alg, obs, EpisodeStats(env.num_envs),
                                              0)
            algs[name] = runner.alg
        first = variants[0][0]
        alg0 = algs[first]
        n_steps = int(compose(base).ppo.num_steps_per_env)
        state = {"obs": obs}

        def collect() -> None:
            torch.set_num_threads(max(threads))
            with torch.inference_mode():
                for _ in range(n_steps):
                    state["obs"], *_ = env.step(alg0.act(state["obs"]))

        def update_case(alg, n: int):
            def run() -> None:
                torch.set_num_threads(n)
                alg.update()
            return run

        cases = {"collect": collect}
        for name in algs:
            for n in threads:
                cases[f"{name}@{n}"] = update_case(algs[name], n)
        times = interleaved(cases, args.rounds)
        torch.set_num_threads(max(threads))
        parts = {name: breakdown(update_case(alg, max(threads))) for name, alg in algs.items()}
    collect_s = float(np.median(times["collect"]))
    out = {"collect_s": collect_s, "num_envs": env.num_envs, "steps_per_env": n_steps,
           "variants": {}}
    print(f"collection of one rollout ({env.num_envs} envs x {n_steps} steps, "
          f"{args.threads} MuJoCo threads): {collect_s:.3f} s")
    print(f"{'variant':<16} {'torch thr':>9} {'update s':>9} {'share':>6} {'vs ' + first:>12}")
    for name in algs:
        for n in threads:
            t = times[f"{name}@{n}"]
            ratio = summary("ratio", t / times[f"{first}@{n}"])
            upd = float(np.median(t))
            share = upd / (upd + collect_s)
            out["variants"][f"{name}@{n}"] = {"update_s": upd, "share": share, **ratio}
            print(f"{name:<16} {n:>9} {upd:>9.3f} {share:>6.0%} "
                  f"{ratio['ratio']:>7.2f} +-{ratio['ratio_iqr']:.2f}")
    print(f"\nself CPU time of one update by kind ({max(threads)} torch threads):")
    for name, shares in parts.items():
        print(f"  {name}: " + ", ".join(f"{k} {v:.0%}" for k, v in shares.items()))
        out["variants"][f"{name}@{max(threads)}"]["breakdown"] = shares
    print(json.dumps(out))


if __name__ == "__main__":
    main()
