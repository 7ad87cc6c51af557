"""Evaluation at training speed: seconds per environment-substep of a whole evaluation
against training collection, rigid and soft, side by side.

Per contact model, two cases run interleaved (eval, collect, eval, collect, ...) for
``--rounds`` rounds after a warm-up round:

- ``eval``: one whole evaluation, :func:`lunarexp.evaluate.traversals.evaluate_run`: every
  scenario of ``cfg.eval``, ``--traversals`` traversals each at ``--duration-scale`` of
  their duration, stored in a temporary SQLite database (a fresh run row per round). Its
  time, set-up, stepping, rollout rows and database writes included, is divided by the
  env-substeps it simulated (traversals x control steps run x physics substeps per control
  step); the wall time's split into those parts is printed beside it.
- ``collect``: training collection, ``--collect-steps`` control steps (one PPO rollout) of
  an env of ``--collect-envs`` robots on the training terrain at ``--difficulty`` (default:
  the evaluation's amplitude, so both stand on the same ground), driven by the stochastic
  actor; actor and ``env.step`` timed, per env-substep. The env first runs
  ``--settle-steps`` control steps so its robots are mid-episode, as in training.

Both use the same actor (``--scale``'s networks, untrained from one torch seed, or
``--checkpoint CONTACT=PATH``): the evaluation its deterministic mean, collection its
Gaussian samples. Each case is timed by the wall clock and by the process's CPU time (on a
machine shared with other work the wall clock counts their time too, the CPU time much
less so). The ratio eval / collect is taken within a round and reported as the median over
rounds with its interquartile range (``*_iqr``). The batch width matters (the per-substep
Python work and thread hand-overs are shared by the batch): keep ``--traversals`` at the
evaluation's own count (100 at the report's scale) and shorten ``--duration-scale`` to stay
quick. Each traversal starts with the drop from the spawn height (in soil it overshoots
the standing depth and takes about 1.5 s to settle), which these short traversals weight
far more than a 25-50 s one does: the eval side is measured on a different mix. The last
lines project, from the measured soft rates, the wall time of 100 traversals of every
scenario at full duration on this machine (a projection: the full-length traversals weight
the drop less and store the same rows per step), and print a JSON object.

    python benchmarks/eval_traversals.py [--traversals 100] [--duration-scale 0.04]
        [--collect-envs 256] [--rounds 3] [--contacts rigid,soft] [--checkpoint soft=PATH]
    python benchmarks/eval_traversals.py --quick   # seconds: checks that it runs
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import lunarexp  # noqa: F401  (first: sets GOMP_SPINCOUNT before torch loads libgomp)

# isort: split
import numpy as np
import torch
from omegaconf import OmegaConf
from sqlalchemy import insert

from lunarexp.config import compose
from lunarexp.db import Run, open_db
from lunarexp.envs import make_env
from lunarexp.evaluate import traversals as tv
from lunarexp.evaluate.driver import scenario_steps
from lunarexp.train.checkpoints import load_checkpoint
from lunarexp.train.trainer import make_runner, set_threads

from timing import interleaved, summary  # benchmarks/timing.py, beside this

QUICK = {
    "traversals": 4,
    "duration_scale": 0.004,
    "collect_envs": 4,
    "collect_steps": 2,
    "settle_steps": 2,
    "rounds": 1,
}
"""``--quick``: a few traversals of a few steps, one round (a test runs it)."""

PHASES = ("setup", "simulate", "rows", "store")
"""Parts of an evaluation timed apart: env set-up, stepping and recording (setup excluded),
rollout rows and metrics, database writes."""


def loadavg() -> str:
    with open("/proc/loadavg") as f:
        return " ".join(f.read().split()[:3])


def substeps_of(cfg) -> int:
    return int(round(float(cfg.contact.physics_hz) / float(cfg.env.control_hz)))


class EvalCase:
    """One whole evaluation per call, timed by phase through the module's own stages."""

    def __init__(self, cfg, policy, mass_kg: float, engine, contact: str):
        self.cfg, self.policy, self.mass_kg, self.engine = cfg, policy, mass_kg, engine
        self.contact = contact
        self.env_substeps = 0
        self.phase_s = dict.fromkeys(PHASES, 0.0)
        self.rounds: list[dict[str, float]] = []
        self.cpu_s: list[float] = []
        """Process CPU seconds per env-substep, one per call."""

    def _timed(self, name: str, fn, count=None):
        def wrapped(*a, **k):
            t0 = time.perf_counter()
            out = fn(*a, **k)
            self.phase_s[name] += time.perf_counter() - t0
            if count is not None:
                count(out)
            return out

        return wrapped

    def _count(self, trace) -> None:
        # Control steps the batch ran: up to the last traversal's end (a diverged one's
        # step was run, not recorded).
        steps = int((trace.length + trace.diverged).max())
        self.env_substeps += len(trace.length) * steps * substeps_of(self.cfg)

    def __call__(self) -> float:
        self.env_substeps, self.phase_s = 0, dict.fromkeys(PHASES, 0.0)
        with self.engine.begin() as conn:
            run_id = conn.execute(
                insert(Run).returning(Run.id),
                [
                    {
                        "config_hash": f"benchmark-{self.contact}-{len(self.rounds)}",
                        "contact": self.contact,
                        "seed": 0,
                        "status": "running",
                        "config": {},
                    }
                ],
            ).scalar_one()
        saved = {name: getattr(tv, attr) for name, attr in self._stages()}
        try:
            for name, attr in self._stages():
                setattr(
                    tv,
                    attr,
                    self._timed(name, saved[name], self._count if name == "simulate" else None),
                )
            t0, c0 = time.perf_counter(), time.process_time()
            tv.evaluate_run(
                self.cfg, self.policy, self.engine, run_id, self.mass_kg, progress=False
            )
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        finally:
            for name, attr in self._stages():
                setattr(tv, attr, saved[name])
        self.phase_s["simulate"] -= self.phase_s["setup"]  # set-up runs inside run_scenario
        self.rounds.append(
            {
                "wall_s": wall,
                **{f"{k}_s": v for k, v in self.phase_s.items()},
                "env_substeps": self.env_substeps,
            }
        )
        self.cpu_s.append(cpu / self.env_substeps)
        return wall / self.env_substeps

    @staticmethod
    def _stages():
        """(phase, attribute of lunarexp.evaluate.traversals that evaluate_run calls)."""
        return [
            ("setup", "setup_scenario"),
            ("simulate", "run_scenario"),
            ("rows", "_rollout_rows"),
            ("store", "store_rollouts"),
        ]


class CollectCase:
    """``steps`` control steps of training collection per call, actor and env.step timed."""

    def __init__(self, env, actor, steps: int):
        self.env, self.actor, self.steps = env, actor, steps
        self.obs = env.get_observations()
        self.cpu_s: list[float] = []
        """Process CPU seconds per env-substep, one per call."""

    def run(self, steps: int) -> tuple[float, float]:
        """Wall and CPU seconds of ``steps`` control steps."""
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            with torch.inference_mode():
                actions = self.actor(self.obs, stochastic_output=True)
            self.obs, _, _, _ = self.env.step(actions)
        return time.perf_counter() - t0, time.process_time() - c0

    def __call__(self) -> float:
        wall, cpu = self.run(self.steps)
        env_substeps = self.steps * self.env.num_envs * self.env.substeps
        self.cpu_s.append(cpu / env_substeps)
        return wall / env_substeps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--traversals", type=int, default=100, help="traversals per scenario")
    ap.add_argument(
        "--duration-scale",
        type=float,
        default=0.04,
        help="fraction of each scenario's duration (0.04: 2 s slow, 1 s fast)",
    )
    ap.add_argument("--collect-envs", type=int, default=256)
    ap.add_argument("--collect-steps", type=int, default=24, help="control steps per round")
    ap.add_argument(
        "--settle-steps",
        type=int,
        default=50,
        help="collection steps run before timing (mid-episode, as in training)",
    )
    ap.add_argument(
        "--difficulty",
        type=float,
        default=None,
        help="collection terrain difficulty (default: eval.terrain_difficulty)",
    )
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds after a warm-up")
    ap.add_argument("--contacts", default="rigid,soft")
    ap.add_argument("--scale", default="quick", help="scale preset of the actor's networks")
    ap.add_argument(
        "--checkpoint",
        action="append",
        default=[],
        metavar="CONTACT=PATH",
        help="rsl-rl checkpoint of that contact model's actor (repeatable)",
    )
    ap.add_argument("--quick", action="store_true", help="seconds-long run: " + str(QUICK))
    args = ap.parse_args()
    if args.quick:
        for key, value in QUICK.items():
            setattr(args, key, value)
    checkpoints = dict(text.split("=", 1) for text in args.checkpoint)
    contacts = args.contacts.split(",")
    load_start = loadavg()
    engine = open_db(f"sqlite:///{Path(tempfile.mkdtemp()) / 'eval_bench.db'}")

    cases, evals, cfgs = {}, {}, {}
    for contact in contacts:
        cfg = compose(
            [
                f"scale={args.scale}",
                f"contact={contact}",
                f"scale.eval_traversals={args.traversals}",
                f"scale.eval_duration_scale={args.duration_scale}",
                "runtime.progress=false",
            ]
        )
        set_threads(cfg)
        difficulty = (
            float(cfg.eval.terrain_difficulty) if args.difficulty is None else args.difficulty
        )
        env = make_env(cfg, num_envs=args.collect_envs, seed=0, terrain_difficulty=difficulty)
        torch.manual_seed(0)  # the same initial actor weights for every contact model
        runner = make_runner(env, cfg)
        if contact in checkpoints:
            load_checkpoint(runner, checkpoints[contact])
        collect = CollectCase(env, runner.alg.actor, args.collect_steps)
        collect.run(args.settle_steps)
        evals[contact] = EvalCase(
            cfg, runner.get_inference_policy(), env.total_mass_kg, engine, contact
        )
        cases[f"eval_{contact}"] = evals[contact]
        cases[f"collect_{contact}"] = collect
        cfgs[contact] = cfg

    t = interleaved(cases, rounds=args.rounds, warmup_rounds=1)
    # CPU seconds per env-substep by round, the warm-up round dropped as interleaved does.
    cpu = {name: np.asarray(case.cpu_s[1:]) for name, case in cases.items()}
    print(
        f"{args.traversals} traversals x {args.duration_scale} of each scenario; collection "
        f"{args.collect_envs} envs x {args.collect_steps} steps; rounds={args.rounds}; "
        f"load average: start {load_start}, end {loadavg()}; medians over rounds"
    )
    print(
        f"{'us per env-substep':18s} {'eval':>8s} {'collect':>8s} {'ratio':>6s} "
        f"{'eval cpu':>9s} {'collect cpu':>12s} {'ratio':>6s}   eval wall split: "
        + " / ".join(PHASES)
    )
    out: dict[str, float] = {}
    for contact in contacts:
        ev, co = t[f"eval_{contact}"], t[f"collect_{contact}"]
        ev_cpu, co_cpu = cpu[f"eval_{contact}"], cpu[f"collect_{contact}"]
        kept = evals[contact].rounds[1:]
        shares = {p: float(np.median([r[f"{p}_s"] / r["wall_s"] for r in kept])) for p in PHASES}
        print(
            f"{contact:18s} {1e6 * np.median(ev):8.2f} {1e6 * np.median(co):8.2f} "
            f"{np.median(ev / co):6.2f} {1e6 * np.median(ev_cpu):9.2f} "
            f"{1e6 * np.median(co_cpu):12.2f} {np.median(ev_cpu / co_cpu):6.2f}   "
            + " / ".join(f"{100 * shares[p]:.0f} %" for p in PHASES)
        )
        out.update(summary(f"{contact}_eval_us_per_env_substep", 1e6 * ev, 2))
        out.update(summary(f"{contact}_collect_us_per_env_substep", 1e6 * co, 2))
        out.update(summary(f"{contact}_eval_over_collect", ev / co, 3))
        out.update(summary(f"{contact}_eval_cpu_us_per_env_substep", 1e6 * ev_cpu, 2))
        out.update(summary(f"{contact}_collect_cpu_us_per_env_substep", 1e6 * co_cpu, 2))
        out.update(summary(f"{contact}_eval_over_collect_cpu", ev_cpu / co_cpu, 3))
        out.update({f"{contact}_eval_{p}_share": round(shares[p], 3) for p in PHASES})
    if "soft" in contacts:
        cfg = cfgs["soft"]
        at_full = OmegaConf.merge(cfg, {"scale": {"eval_duration_scale": 1.0}})
        full = (
            100 * sum(scenario_steps(at_full, sc) for sc in cfg.eval.scenarios) * substeps_of(cfg)
        )
        seconds = float(np.median(t["eval_soft"])) * full
        cores = os.cpu_count() or 1
        ideal = float(np.median(cpu["eval_soft"])) * full / cores
        print(
            f"projected wall time of 100 + 100 soft traversals (every scenario, full "
            f"duration, {full:,} env-substeps) on this machine: {seconds:.0f} s "
            f"({seconds / 60:.1f} min) at this run's wall rate (with the load it had); "
            f"{ideal:.0f} s ({ideal / 60:.1f} min) as its CPU time / {cores} cores (the "
            "cores to itself, scaling perfectly)"
        )
        out["soft_100_per_scenario_extrapolated_s"] = round(seconds, 1)
        out["soft_100_per_scenario_cpu_over_cores_s"] = round(ideal, 1)
    out["loadavg_start"], out["loadavg_end"] = load_start, loadavg()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
