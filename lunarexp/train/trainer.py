"""PPO training of one run: rsl-rl-lib's PPO driven by our own iteration loop.

We construct rsl-rl's ``OnPolicyRunner`` (models, PPO, storage) but run the loop here,
mirroring ``OnPolicyRunner.learn``: its ``load()`` + ``learn()`` would restart iteration
numbering and overwrite checkpoint files, while a resumed or transferred run must
continue its count, set curricula per iteration and log each iteration to the database.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from lunarexp.db import delete_iterations_after, write_iteration
from lunarexp.train.checkpoints import latest_checkpoint, load_checkpoint, save_checkpoint
from lunarexp.train.curriculum import Schedule, reward_factor, schedule_from_config, terrain_difficulty
from lunarexp.train.ppo_config import rsl_rl_train_cfg
from lunarexp.train.signals import RunInterrupted, StopTraining

__all__ = ["StopTraining", "TrainResult", "Trainer", "make_runner", "set_threads"]


@dataclass
class TrainResult:
    iterations: int
    checkpoint: Path | None
    wall_s: float
    steps_per_s: float
    policy: object = None
    """Deterministic actor (rsl-rl MLPModel in eval mode), observation normaliser included."""
    mass_kg: float = 0.0
    """Total robot mass of the trained model (for cost of transport)."""


def set_threads(cfg) -> None:
    n = int(cfg.runtime.torch_threads) or (os.cpu_count() or 1)
    torch.set_num_threads(n)


def make_runner(env, cfg):
    """rsl-rl OnPolicyRunner on CPU with a fresh train config (its prints are swallowed)."""
    from rsl_rl.runners import OnPolicyRunner

    with contextlib.redirect_stdout(io.StringIO()):
        return OnPolicyRunner(env, rsl_rl_train_cfg(cfg), log_dir=None, device="cpu")


class Trainer:
    """Trains ``cfg`` into ``artifact_dir``; rows go to ``train_iterations`` of run_id."""

    def __init__(self, cfg, engine, run_id: int, artifact_dir: str | Path, *,
                 on_checkpoint=None, on_iteration=None, progress: bool | None = None):
        """``on_checkpoint(iteration)`` runs after each checkpoint is saved;
        ``on_iteration(iteration, row)`` after each iteration's row is written (``row``: the
        columns given to ``write_iteration``, with ``terms`` and ``extra`` as dicts); it may
        raise :class:`StopTraining` to end training."""
        self.cfg = cfg
        self.engine = engine
        self.run_id = run_id
        self.dir = Path(artifact_dir)
        self.schedule: Schedule = schedule_from_config(cfg)
        self.on_checkpoint = on_checkpoint
        self.on_iteration = on_iteration
        self.progress = cfg.runtime.progress if progress is None else progress

    def train(self, init_checkpoint: Path | None = None, init_iteration: int = 0) -> TrainResult:
        """Train to ``scale.iterations``.

        Starts from, in order: this run's own latest checkpoint (resume after a kill), else
        ``init_checkpoint`` (transfer from the rigid twin) counted as ``init_iteration``
        iterations done, else from scratch.
        """
        from lunarexp.envs import make_env

        cfg, s = self.cfg, self.schedule
        set_threads(cfg)
        torch.manual_seed(int(cfg.seed))
        np.random.seed(int(cfg.seed))

        start = 0
        source = None
        own = latest_checkpoint(self.dir)
        if own is not None:
            start, source = own
        elif init_checkpoint is not None:
            start, source = int(init_iteration), Path(init_checkpoint)

        env = make_env(cfg, terrain_difficulty=terrain_difficulty(s, start, cfg.terrain.difficulty))
        runner = make_runner(env, cfg)
        if source is not None:
            load_checkpoint(runner, source)
        # Iterations after the checkpoint are trained again: their old rows are replaced.
        delete_iterations_after(self.engine, self.run_id, start)
        infos = {"config_seed": int(cfg.seed), "obs_normalization": bool(cfg.ppo.obs_normalization)}
        if start >= s.total_iterations:
            last = latest_checkpoint(self.dir)
            path = last[1] if last else self._save(runner, start, infos)
            return TrainResult(start, path, 0.0, 0.0, runner.get_inference_policy(),
                               env.total_mass_kg)
        writer = self._tensorboard()
        alg = runner.alg
        alg.train_mode()
        obs = env.get_observations()
        n_steps = int(cfg.ppo.num_steps_per_env)
        ep_reward, ep_len = torch.zeros(env.num_envs), torch.zeros(env.num_envs)
        rew_buf, len_buf = deque(maxlen=100), deque(maxlen=100)
        t_start = time.time()
        steps_done = 0
        it = start
        bar = self._bar(start, s.total_iterations)
        try:
            for it in range(start, s.total_iterations):
                t0 = time.time()
                factor = reward_factor(s, it)
                env.rewards.curriculum_factor = factor
                difficulty = terrain_difficulty(s, it, cfg.terrain.difficulty)
                env.set_terrain_difficulty(difficulty)
                term_sums: dict[str, float] = {}
                divergences = 0.0
                with torch.inference_mode():
                    for _ in range(n_steps):
                        actions = alg.act(obs)
                        obs, rewards, dones, extras = env.step(actions)
                        alg.process_env_step(obs, rewards, dones, extras)
                        ep_reward += rewards
                        ep_len += 1
                        done_ids = dones.nonzero(as_tuple=False).flatten()
                        if len(done_ids):
                            rew_buf.extend(ep_reward[done_ids].tolist())
                            len_buf.extend(ep_len[done_ids].tolist())
                            ep_reward[done_ids] = 0
                            ep_len[done_ids] = 0
                        for k, v in extras["log"].items():
                            term_sums[k] = term_sums.get(k, 0.0) + float(v)
                        divergences += extras["log"]["/divergence/resets"]
                    collect_s = time.time() - t0
                    alg.compute_returns(obs)
                losses = alg.update()
                dt = time.time() - t0
                steps = n_steps * env.num_envs
                steps_done += steps
                done_its = it + 1
                mean_reward = float(np.mean(rew_buf)) if rew_buf else float(ep_reward.mean())
                mean_len = float(np.mean(len_buf)) if len_buf else float(ep_len.mean())
                terms = {k.removeprefix("/reward/"): v / n_steps
                         for k, v in term_sums.items() if k.startswith("/reward/")}
                extra = {
                    "collect_s": collect_s,
                    "learn_s": dt - collect_s,
                    "divergence_resets": divergences,
                    "terminations": term_sums.get("/episode/terminations", 0.0),
                    "action_std": float(alg.get_policy().output_std.detach().mean()),
                    **{f"loss_{k}": float(v) for k, v in losses.items()},
                }
                row = dict(
                    mean_reward=mean_reward, mean_episode_length=mean_len,
                    steps_per_s=steps / dt, iteration_time_s=dt,
                    reward_curriculum=factor, terrain_difficulty=difficulty,
                    terms=terms, extra=extra,
                )
                write_iteration(self.engine, self.run_id, done_its, **row)
                # From here the policy and the database both hold done_its iterations: an
                # interrupt now checkpoints them as such.
                it = done_its
                self._log_tb(writer, done_its, mean_reward, mean_len, steps / dt, factor,
                             difficulty, terms, extra)
                if bar is not None:
                    bar.set_postfix(reward=f"{mean_reward:.2f}", steps_s=f"{steps / dt:.0f}",
                                    refresh=False)
                    bar.update(1)
                if self._should_save(done_its):
                    self._save(runner, done_its, infos)
                if self.on_iteration is not None:
                    self.on_iteration(done_its, row)
        except (KeyboardInterrupt, RunInterrupted):
            self._save(runner, it, infos)
            raise RunInterrupted(f"interrupted after {it} iterations; checkpoint saved")
        finally:
            if bar is not None:
                bar.close()
            if writer is not None:
                writer.close()
        wall = time.time() - t_start
        path = self._save(runner, s.total_iterations, infos)
        return TrainResult(s.total_iterations, path, wall, steps_done / max(wall, 1e-9),
                           runner.get_inference_policy(), env.total_mass_kg)

    def _should_save(self, done_its: int) -> bool:
        s = self.schedule
        return (done_its % int(self.cfg.ppo.save_interval) == 0
                or done_its == s.transfer_iteration or done_its == s.total_iterations)

    def _save(self, runner, iteration: int, infos: dict) -> Path:
        path = save_checkpoint(runner, self.dir, iteration, infos)
        if self.on_checkpoint is not None:
            self.on_checkpoint(iteration)
        return path

    def _bar(self, start: int, total: int):
        if not self.progress:
            return None
        from tqdm import tqdm

        label = getattr(self.cfg.contact, "name", "run")
        return tqdm(total=total, initial=start, desc=f"train {label} seed {self.cfg.seed}",
                    unit="it", dynamic_ncols=True)

    def _tensorboard(self):
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:  # tensorboard comes with rsl-rl-lib; stay usable without it
            return None
        return SummaryWriter(log_dir=str(self.dir / "tensorboard"), flush_secs=30)

    @staticmethod
    def _log_tb(writer, it, mean_reward, mean_len, steps_s, factor, difficulty, terms, extra):
        if writer is None:
            return
        writer.add_scalar("Train/mean_reward", mean_reward, it)
        writer.add_scalar("Train/mean_episode_length", mean_len, it)
        writer.add_scalar("Perf/steps_per_s", steps_s, it)
        writer.add_scalar("Curriculum/reward_factor", factor, it)
        writer.add_scalar("Curriculum/terrain_difficulty", difficulty, it)
        for k, v in terms.items():
            writer.add_scalar(f"Reward/{k}", v, it)
        for k, v in extra.items():
            if isinstance(v, (int, float)) and math.isfinite(v):
                writer.add_scalar(f"Extra/{k}", v, it)
