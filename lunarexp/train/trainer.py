"""PPO training of one run: rsl-rl-lib's PPO driven by our own iteration loop.

We construct rsl-rl's ``OnPolicyRunner`` (models, PPO, storage) but run the loop here,
mirroring ``OnPolicyRunner.learn``: its ``load()`` + ``learn()`` would restart iteration
numbering and overwrite checkpoint files, while a resumed or transferred run must
continue its count and set curricula per iteration. What each iteration produced goes to
the sinks the caller hands in (:mod:`lunarexp.train.sinks`: database, TensorBoard,
progress bar); the trainer itself writes nothing but checkpoints.

As rsl-rl's ``learn()`` does with ``check_for_nan``, observations, rewards and losses are
checked for NaN / inf every iteration (``ppo.check_for_nan``): the environment resets a
diverged simulation itself, so a non-finite value here is a bug, and training stops with
:class:`NonFiniteError` instead of learning from it.
"""

from __future__ import annotations

import contextlib
import io
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from rsl_rl.runners import OnPolicyRunner

from lunarexp.envs import make_training_env
from lunarexp.signals import StopTraining, as_interrupted
from lunarexp.train.checkpoints import (
    TornCheckpointError,
    load_checkpoint,
    policy_interface,
    readable_checkpoints,
    save_checkpoint,
)
from lunarexp.train.curriculum import (
    Schedule,
    reward_factor,
    schedule_from_config,
    terrain_difficulty,
)
from lunarexp.train.ppo_config import rsl_rl_train_cfg
from lunarexp.train.sinks import EpisodeStats, IterationRecord, ProgressSink, Sink, TensorBoardSink

__all__ = ["NonFiniteError", "StopTraining", "TrainResult", "Trainer", "make_runner", "set_threads"]


class NonFiniteError(FloatingPointError):
    """A NaN or inf in the observations, rewards or losses of a training iteration."""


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
    start_iteration: int = 0
    """The iteration this process started training from (``iterations`` is where it ended)."""


def set_threads(cfg) -> None:
    """Set torch's intra-op threads to ``runtime.torch_threads`` (0: all cores)."""
    n = int(cfg.runtime.torch_threads) or (os.cpu_count() or 1)
    torch.set_num_threads(n)


def make_runner(env, cfg):
    """rsl-rl OnPolicyRunner on CPU with a fresh train config (its prints are swallowed)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return OnPolicyRunner(env, rsl_rl_train_cfg(cfg), log_dir=None, device="cpu")


class Trainer:
    """Trains ``cfg`` into ``artifact_dir`` (checkpoints, TensorBoard logs), handing each
    iteration's :class:`IterationRecord` to ``sinks`` (the caller's, e.g. the database)
    after its own TensorBoard and progress sinks."""

    def __init__(
        self,
        cfg,
        artifact_dir: str | Path,
        *,
        sinks: Sequence[Sink] = (),
        on_checkpoint=None,
        on_iteration=None,
        progress: bool | None = None,
        say=None,
    ):
        """``on_checkpoint(iteration)`` runs after each checkpoint is saved;
        ``on_iteration(iteration, row)`` after each iteration is recorded and checkpointed
        (``row``: :meth:`IterationRecord.row`); it may raise :class:`StopTraining` to end
        training. ``say(line)`` gets the warning about each unreadable checkpoint a resume
        skips (default: printed)."""
        self.cfg = cfg
        self.dir = Path(artifact_dir)
        self.schedule: Schedule = schedule_from_config(cfg)
        self.on_checkpoint = on_checkpoint
        self.on_iteration = on_iteration
        self.say = say or (lambda line: print(f"[lunarexp] {line}", flush=True))
        show = cfg.runtime.progress if progress is None else progress
        own: list[Sink] = [TensorBoardSink(self.dir / "tensorboard")]
        if show:
            own.append(ProgressSink(f"train {getattr(cfg.contact, 'name', 'run')} seed {cfg.seed}"))
        # The caller's sinks last: an iteration is done once the last of them has it.
        self.sinks: list[Sink] = own + list(sinks)

    def train(self, init_checkpoint: Path | None = None, init_iteration: int = 0) -> TrainResult:
        """Train to ``scale.iterations``.

        Starts from, in order: this run's own newest readable checkpoint (resume after a
        kill; an unreadable, torn one is skipped with a warning through ``say``), else
        ``init_checkpoint`` (transfer from the rigid twin) counted as ``init_iteration``
        iterations done, else from scratch. A checkpoint of another robot or observation
        layout than ``cfg``'s is :class:`lunarexp.train.checkpoints.InterfaceMismatchError`.
        """
        cfg, s = self.cfg, self.schedule
        set_threads(cfg)
        torch.manual_seed(int(cfg.seed))
        np.random.seed(int(cfg.seed))

        start, own, state = self._own_checkpoint()
        source = own
        if own is None and init_checkpoint is not None:
            start, source = int(init_iteration), Path(init_checkpoint)

        difficulty = terrain_difficulty(s, start, cfg.terrain.difficulty)
        env = make_training_env(cfg, terrain_difficulty=difficulty)
        runner = make_runner(env, cfg)
        interface = policy_interface(cfg, env.get_observations(), env.num_actions)
        if source is not None:
            load_checkpoint(runner, source, interface, state)
        infos = {
            "config_seed": int(cfg.seed),
            "obs_normalization": bool(cfg.ppo.obs_normalization),
            "interface": interface,
        }
        if start >= s.total_iterations:
            for sink in self.sinks:
                sink.start(start, s.total_iterations)
                sink.close()
            path = own if own is not None else self._save(runner, start, infos)
            return TrainResult(
                start, path, 0.0, 0.0, runner.get_inference_policy(), env.total_mass_kg, start
            )
        t_start = time.time()
        it = start
        try:
            for sink in self.sinks:
                sink.start(start, s.total_iterations)
            stats = EpisodeStats(env.num_envs)
            obs = env.get_observations()
            runner.alg.train_mode()
            for it in range(start, s.total_iterations):
                obs, rec = self.iteration(env, runner.alg, obs, stats, it)
                for sink in self.sinks:
                    sink.record(rec)
                # From here the policy and the record both hold rec.iteration iterations: an
                # interrupt now checkpoints them as such.
                it = rec.iteration
                if self._should_save(it):
                    self._save(runner, it, infos)
                if self.on_iteration is not None:
                    self.on_iteration(it, rec.row())
        except KeyboardInterrupt as exc:  # SIGINT, SIGTERM: lunarexp.signals
            self._save(runner, it, infos)
            stop = as_interrupted(exc)
            stop.progress = f"after {it} iterations; checkpoint saved"
            if stop is exc:
                raise
            raise stop from exc
        finally:
            for sink in self.sinks:
                sink.close()
        wall = time.time() - t_start
        steps_done = (s.total_iterations - start) * int(cfg.ppo.num_steps_per_env) * env.num_envs
        path = self._save(runner, s.total_iterations, infos)
        return TrainResult(
            s.total_iterations,
            path,
            wall,
            steps_done / max(wall, 1e-9),
            runner.get_inference_policy(),
            env.total_mass_kg,
            start,
        )

    def _own_checkpoint(self) -> tuple[int, Path | None, dict | None]:
        """(iterations, path, state) of this run's newest readable checkpoint, or
        (0, None, None); each unreadable one skipped on the way is said."""
        skipped: list[tuple[Path, TornCheckpointError]] = []
        found = (0, None, None)
        for k, path, state in readable_checkpoints(self.dir):
            if isinstance(state, TornCheckpointError):
                skipped.append((path, state))
                continue
            found = (k, path, state)
            break
        for path, error in skipped:
            instead = (
                f"resuming from {found[1].name}"
                if found[1] is not None
                else "no readable checkpoint of its own is left"
            )
            self.say(f"warning: {error}; skipping {path.name}, {instead}")
        return found

    def iteration(self, env, alg, obs, stats: EpisodeStats, it: int):
        """Collect one rollout and update the policy as iteration ``it`` of the schedule
        (its curricula); (next observations, the record, whose ``extra`` splits the time
        into ``collect_s`` and ``learn_s``)."""
        cfg, s = self.cfg, self.schedule
        check = bool(cfg.ppo.check_for_nan)
        t0 = time.time()
        factor = reward_factor(s, it)
        env.rewards.curriculum_factor = factor
        difficulty = terrain_difficulty(s, it, cfg.terrain.difficulty)
        env.set_terrain_difficulty(difficulty)
        n_steps = int(cfg.ppo.num_steps_per_env)
        stats.begin_iteration()
        with torch.inference_mode():
            for _ in range(n_steps):
                actions = alg.act(obs)
                obs, rewards, dones, extras = env.step(actions)
                if check:
                    _check_finite(
                        it + 1, observations=obs["policy"], critic=obs["critic"], rewards=rewards
                    )
                alg.process_env_step(obs, rewards, dones, extras)
                stats.step(rewards, dones, extras["log"])
            collect_s = time.time() - t0
            alg.compute_returns(obs)
        losses = alg.update()
        if check:
            _check_finite(it + 1, **{f"loss {k}": torch.as_tensor(v) for k, v in losses.items()})
        dt = time.time() - t0
        extra = {
            "collect_s": collect_s,
            "learn_s": dt - collect_s,
            "divergence_resets": stats.total("/divergence/resets"),
            "terminations": stats.total("/episode/terminations"),
            "action_std": float(alg.get_policy().output_std.detach().mean()),
            **{f"loss_{k}": float(v) for k, v in losses.items()},
        }
        rec = IterationRecord(
            iteration=it + 1,
            mean_reward=stats.mean_reward,
            mean_episode_length=stats.mean_length,
            steps_per_s=n_steps * env.num_envs / dt,
            iteration_time_s=dt,
            reward_curriculum=factor,
            terrain_difficulty=difficulty,
            terms=stats.terms(),
            extra=extra,
        )
        return obs, rec

    def _should_save(self, done_its: int) -> bool:
        s = self.schedule
        return (
            done_its % int(self.cfg.ppo.save_interval) == 0
            or done_its == s.transfer_iteration
            or done_its == s.total_iterations
        )

    def _save(self, runner, iteration: int, infos: dict) -> Path:
        path = save_checkpoint(runner, self.dir, iteration, infos)
        if self.on_checkpoint is not None:
            self.on_checkpoint(iteration)
        return path


def _check_finite(iteration: int, **tensors: torch.Tensor) -> None:
    for name, value in tensors.items():
        if not bool(torch.isfinite(value).all()):
            raise NonFiniteError(
                f"iteration {iteration}: non-finite {name} "
                f"({int((~torch.isfinite(value)).sum())} values)"
            )
