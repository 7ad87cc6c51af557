"""Environment step cost against bare MuJoCo Batch stepping of the same model.

Times, at N envs on T threads (MuJoCo Batch and numba alike):
  (a) bare ``mujoco.batch.Batch`` substeps of the rigid model, on a plane and on the Perlin
      heightfield, ``physics_hz / control_hz`` substeps per call as the env does;
  (b) ``QuadrupedEnv.step`` with zero actions, rigid contact, flat ground;
  (c) the same with RFT (soft) contact;
  (d) inside (c), the RFT kernel calls alone (``env.contact.wrenches`` wrapped with a timer);
  (e) with ``--variant NAME=KEY=VALUE,...`` (repeatable): ``QuadrupedEnv.step`` with zero
      actions, rigid contact on the Perlin heightfield, once under the config as given
      (``rigid_hf``) and once per variant with its overrides (e.g.
      ``--variant feet=physics.collide=feet``), each variant's speed-up over ``rigid_hf``
      taken within a round as the other ratios are;
  (f) with ``--soft-variant NAME=KEY=VALUE,...`` (repeatable): (c) under those overrides
      (e.g. ``--soft-variant rft3d=contact=rft3d``, the 3D-RFT model), settled alike, each
      one's substep time over (c)'s taken within a round.
The cases run interleaved (bare, rigid, soft, bare, rigid, soft, ...) for ``--rounds``
rounds after a warm-up round; each ratio is taken within a round and reported as the
median over rounds with its interquartile range (``*_iqr``). Prints a table, then as the
last line a JSON object with the summary ratios.

    python benchmarks/env_step.py [--num-envs 256] [--threads 2] [--steps 20] [--rounds 9]
        [--variant NAME=KEY=VALUE,KEY=VALUE ...] [--soft-variant NAME=KEY=VALUE,... ...]
"""

from __future__ import annotations

import argparse
import json
import os
import time

import lunarexp  # noqa: F401  (first: sets GOMP_SPINCOUNT before torch loads libgomp)

# isort: split
import mujoco
import mujoco.batch
import numba
import numpy as np
import torch

from lunarexp.config import compose
from lunarexp.envs import make_env

from timing import interleaved, parse_variant, summary  # benchmarks/timing.py, beside this


def loadavg() -> str:
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def bare_batch_s_per_substep(env, threads: int, calls: int) -> float:
    """Seconds per substep of a fresh Batch of env.model started from env's current state."""
    batch = mujoco.batch.Batch(env.model, env.num_envs, threads, persistent=True)
    batch.bind("qpos")[:] = env.qpos
    batch.bind("qvel")[:] = env.qvel
    batch.bind("ctrl")[:] = env.ctrl
    batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
    batch.step(nstep=env.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)  # warm-up
    t0 = time.perf_counter()
    for _ in range(calls):
        batch.step(nstep=env.substeps, stage=mujoco.mjtStage.mjSTAGE_VEL)
    return (time.perf_counter() - t0) / (calls * env.substeps)


def env_s_per_step(env, steps: int, warmup: int = 3) -> float:
    zero = torch.zeros(env.num_envs, env.num_actions)
    for _ in range(warmup):
        env.step(zero)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(zero)
    return (time.perf_counter() - t0) / steps


def _unless_overridden(base: list[str], overrides: list[str]) -> list[str]:
    """The ``base`` overrides whose keys ``overrides`` does not set (a config group such as
    ``contact`` may be chosen once only)."""
    keys = {o.partition("=")[0] for o in overrides}
    return [o for o in base if o.partition("=")[0] not in keys]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--num-envs", type=int, default=256)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=20, help="control steps timed per case and round")
    ap.add_argument("--rounds", type=int, default=9, help="interleaved rounds after a warm-up")
    ap.add_argument("--soft-steps", type=int, default=6, help="soft control steps per round")
    ap.add_argument(
        "--settle-steps",
        type=int,
        default=100,
        help="soft control steps run before timing, to come to rest",
    )
    ap.add_argument(
        "--variant",
        action="append",
        type=parse_variant,
        default=[],
        help="NAME=KEY=VALUE,... : also time the rigid heightfield step under "
        "these overrides (repeatable)",
    )
    ap.add_argument(
        "--soft-variant",
        action="append",
        type=parse_variant,
        default=[],
        help="NAME=KEY=VALUE,... : also time the soft step under these overrides "
        "(repeatable), e.g. rft3d=contact=rft3d",
    )
    args = ap.parse_args()
    variants = dict(args.variant)
    soft_variants = dict(args.soft_variant)
    n, threads = args.num_envs, args.threads
    numba.set_num_threads(threads)
    torch.set_num_threads(1)
    load_start = loadavg()
    common = [f"runtime.sim_threads={threads}"]

    rigid = make_env(compose(common + ["contact=rigid", "terrain=flat"]), num_envs=n, seed=0)
    rigid_hf = make_env(
        compose(common + ["contact=rigid", "terrain=perlin_gentle"]),
        num_envs=n,
        seed=0,
        terrain_difficulty=0.5,
    )
    variant_envs = {
        name: make_env(
            compose(common + ["contact=rigid", "terrain=perlin_gentle"] + overrides),
            num_envs=n,
            seed=0,
            terrain_difficulty=0.5,
        )
        for name, overrides in variants.items()
    }
    for e in (rigid, rigid_hf, *variant_envs.values()):  # settle onto the ground
        env_s_per_step(e, 10, warmup=0)
    soft = make_env(compose(common + ["contact=soft", "terrain=flat"]), num_envs=n, seed=0)
    # Settle to rest in the soil (2 s of simulated time): the drop overshoots to ~37 mm and
    # takes ~1.5 s to come back to the standing depth, which sets how many faces are wet.
    env_s_per_step(soft, args.settle_steps, warmup=0)
    soft_variant_envs = {
        name: make_env(
            compose(
                common + _unless_overridden(["contact=soft", "terrain=flat"], overrides) + overrides
            ),
            num_envs=n,
            seed=0,
        )
        for name, overrides in soft_variants.items()
    }
    for e in soft_variant_envs.values():
        env_s_per_step(e, args.settle_steps, warmup=0)
    depth_mm = 1e3 * float(soft.foot_sinkage_m.mean())
    kernel_s = [0.0]
    wrenches = soft.contact.wrenches

    def timed(*a):
        t = time.perf_counter()
        out = wrenches(*a)
        kernel_s[0] += time.perf_counter() - t
        return out

    soft.contact.wrenches = timed
    kernel_per_round: list[float] = []

    def soft_case() -> float:
        kernel_s[0] = 0.0
        step_s = env_s_per_step(soft, args.soft_steps, warmup=0)
        kernel_per_round.append(kernel_s[0] / (args.soft_steps * soft.substeps))
        return step_s

    # Bare, rigid and soft in turn, every round: a ratio is taken within one round.
    t = interleaved(
        {
            "bare_flat": lambda: bare_batch_s_per_substep(rigid, threads, args.steps),
            "bare_hf": lambda: bare_batch_s_per_substep(rigid_hf, threads, args.steps),
            "rigid_step": lambda: env_s_per_step(rigid, args.steps, warmup=0),
            "soft_step": soft_case,
            **(
                {"rigid_hf_step": lambda: env_s_per_step(rigid_hf, args.steps, warmup=0)}
                if variants
                else {}
            ),
            **{
                f"variant_{name}": (lambda e=e: env_s_per_step(e, args.steps, warmup=0))
                for name, e in variant_envs.items()
            },
            **{
                f"soft_variant_{name}": (lambda e=e: env_s_per_step(e, args.soft_steps, warmup=0))
                for name, e in soft_variant_envs.items()
            },
        },
        rounds=args.rounds,
        warmup_rounds=1,
    )
    rft_sub = np.asarray(kernel_per_round[1:])  # the warm-up round dropped, as interleaved does
    rigid_sub = t["rigid_step"] / rigid.substeps
    soft_sub = t["soft_step"] / soft.substeps
    med = {k: float(np.median(v)) for k, v in t.items()}

    rows = [
        (
            "bare Batch, plane",
            f"{n / med['bare_flat']:,.0f} env-substeps/s",
            f"{med['bare_flat'] * 1e3:.3f} ms",
        ),
        (
            "bare Batch, heightfield",
            f"{n / med['bare_hf']:,.0f} env-substeps/s",
            f"{med['bare_hf'] * 1e3:.3f} ms",
        ),
        (
            f"rigid env step ({rigid.substeps} substeps)",
            f"{1 / med['rigid_step']:,.1f} steps/s",
            f"{np.median(rigid_sub) * 1e3:.3f} ms",
        ),
        (
            f"soft env step ({soft.substeps} substeps)",
            f"{1 / med['soft_step']:,.1f} steps/s",
            f"{np.median(soft_sub) * 1e3:.3f} ms",
        ),
        (
            f"RFT kernel call ({4 * n} feet)",
            f"{1 / np.median(rft_sub):,.0f} calls/s",
            f"{np.median(rft_sub) * 1e3:.3f} ms",
        ),
    ]
    if variants:
        rows.append(
            (
                "rigid env step, heightfield",
                f"{1 / med['rigid_hf_step']:,.1f} steps/s",
                f"{med['rigid_hf_step'] / rigid_hf.substeps * 1e3:.3f} ms",
            )
        )
    for name, e in variant_envs.items():
        speedup = float(np.median(t["rigid_hf_step"] / t[f"variant_{name}"]))
        rows.append(
            (
                f"  variant {name} (x{speedup:.2f})",
                f"{1 / med[f'variant_{name}']:,.1f} steps/s",
                f"{med[f'variant_{name}'] / e.substeps * 1e3:.3f} ms",
            )
        )
    for name, e in soft_variant_envs.items():
        ratio = float(np.median(t[f"soft_variant_{name}"] / t["soft_step"]))
        sink_mm = 1e3 * float(e.foot_sinkage_m.mean())
        rows.append(
            (
                f"  soft variant {name} (x{ratio:.2f}, {sink_mm:.1f} mm)",
                f"{1 / med[f'soft_variant_{name}']:,.1f} steps/s",
                f"{med[f'soft_variant_{name}'] / e.substeps * 1e3:.3f} ms",
            )
        )
    print(
        f"N={n} threads={threads} OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY')} "
        f"GOMP_SPINCOUNT={os.environ.get('GOMP_SPINCOUNT')} "
        f"rounds={args.rounds} load average: start {load_start}, end {loadavg()}"
    )
    print(f"soft feet at rest, mean sinkage {depth_mm:.1f} mm; medians over rounds")
    print(f"{'case':38s} {'rate':>22s} {'time per substep':>18s}")
    for name, rate, per in rows:
        print(f"{name:38s} {rate:>22s} {per:>18s}")
    out: dict[str, float] = {}
    # env-substeps (N per Batch substep), as the README quotes them
    out.update(summary("bare_substeps_per_s", n / t["bare_flat"], 1))
    out.update(summary("rigid_env_steps_per_s", 1 / t["rigid_step"], 2))
    out.update(summary("soft_env_steps_per_s", 1 / t["soft_step"], 2))
    out.update(summary("rigid_overhead", rigid_sub / t["bare_flat"]))
    out.update(summary("soft_substep_over_rigid", soft_sub / rigid_sub))
    out.update(summary("rft_share", rft_sub / soft_sub))
    for name in variant_envs:
        out.update(summary(f"variant_{name}_speedup", t["rigid_hf_step"] / t[f"variant_{name}"], 3))
    for name, e in soft_variant_envs.items():
        out.update(
            summary(
                f"soft_variant_{name}_over_soft",
                (t[f"soft_variant_{name}"] / e.substeps) / soft_sub,
            )
        )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
