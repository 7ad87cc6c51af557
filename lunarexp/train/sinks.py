"""Per-iteration bookkeeping of training: what one PPO iteration produced, and the sinks
that record it (database, TensorBoard, progress bar, callbacks).

The trainer builds one :class:`IterationRecord` per iteration with an
:class:`EpisodeStats` and hands it to every sink in order; the iteration counts as done
(an interrupt then checkpoints it) once the last sink has recorded it, so the sink that
is the record (the database, see ``lunarexp.db.DatabaseSink``) goes last. Sinks know
nothing of PPO; the trainer knows nothing of where records go.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import torch

from lunarexp.progress import progress_bar


@dataclass(frozen=True)
class IterationRecord:
    """What iteration ``iteration`` (1-based: the count of iterations done) produced.

    ``terms``: mean per-step value of each reward term (weighted, as summed into the
    reward); ``extra``: timings (s), losses, divergence resets, terminations, action std.
    """

    iteration: int
    mean_reward: float
    mean_episode_length: float
    steps_per_s: float
    iteration_time_s: float
    reward_curriculum: float
    terrain_difficulty: float
    terms: Mapping[str, float] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)

    def row(self) -> dict[str, Any]:
        """The columns of ``train_iterations`` (``terms`` and ``extra`` as plain dicts)."""
        return dict(
            mean_reward=self.mean_reward,
            mean_episode_length=self.mean_episode_length,
            steps_per_s=self.steps_per_s,
            iteration_time_s=self.iteration_time_s,
            reward_curriculum=self.reward_curriculum,
            terrain_difficulty=self.terrain_difficulty,
            terms=dict(self.terms),
            extra=dict(self.extra),
        )


class Sink(Protocol):
    """Receives the records of one training: ``start`` once, ``record`` per iteration,
    ``close`` at the end (also after an error)."""

    def start(self, start_iteration: int, total_iterations: int) -> None: ...

    def record(self, rec: IterationRecord) -> None: ...

    def close(self) -> None: ...


class EpisodeStats:
    """Running episode returns and lengths (last 100 finished episodes) and per-iteration
    sums of the env's ``extras["log"]`` scalars."""

    def __init__(self, num_envs: int, window: int = 100) -> None:
        self.ep_reward = torch.zeros(num_envs)
        self.ep_len = torch.zeros(num_envs)
        self.rewards: deque[float] = deque(maxlen=window)
        self.lengths: deque[float] = deque(maxlen=window)
        self.log_sums: dict[str, float] = {}
        self.steps = 0

    def begin_iteration(self) -> None:
        self.log_sums = {}
        self.steps = 0

    def step(self, rewards: torch.Tensor, dones: torch.Tensor, log: Mapping[str, float]) -> None:
        self.ep_reward += rewards
        self.ep_len += 1
        done_ids = dones.nonzero(as_tuple=False).flatten()
        if len(done_ids):
            self.rewards.extend(self.ep_reward[done_ids].tolist())
            self.lengths.extend(self.ep_len[done_ids].tolist())
            self.ep_reward[done_ids] = 0
            self.ep_len[done_ids] = 0
        for k, v in log.items():
            self.log_sums[k] = self.log_sums.get(k, 0.0) + float(v)
        self.steps += 1

    @property
    def mean_reward(self) -> float:
        return float(np.mean(self.rewards)) if self.rewards else float(self.ep_reward.mean())

    @property
    def mean_length(self) -> float:
        return float(np.mean(self.lengths)) if self.lengths else float(self.ep_len.mean())

    def terms(self) -> dict[str, float]:
        """Per-step means of the ``/reward/<term>`` scalars of this iteration."""
        n = max(self.steps, 1)
        return {
            k.removeprefix("/reward/"): v / n
            for k, v in self.log_sums.items()
            if k.startswith("/reward/")
        }

    def total(self, key: str) -> float:
        return self.log_sums.get(key, 0.0)


class ProgressSink:
    """A tqdm bar over the iterations, with the running reward and speed."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.bar = None

    def start(self, start_iteration: int, total_iterations: int) -> None:
        self.bar = progress_bar(total_iterations, self.label, initial=start_iteration, unit="it")

    def record(self, rec: IterationRecord) -> None:
        self.bar.set_postfix(
            reward=f"{rec.mean_reward:.2f}", steps_s=f"{rec.steps_per_s:.0f}", refresh=False
        )
        self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class TensorBoardSink:
    """TensorBoard scalars under ``log_dir`` (Train/, Perf/, Curriculum/, Reward/, Extra/);
    does nothing where tensorboard is not installed."""

    def __init__(self, log_dir: str | Path) -> None:
        self.log_dir = Path(log_dir)
        self.writer = None

    def start(self, start_iteration: int, total_iterations: int) -> None:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:  # tensorboard comes with rsl-rl-lib; stay usable without it
            return
        self.writer = SummaryWriter(log_dir=str(self.log_dir), flush_secs=30)

    def record(self, rec: IterationRecord) -> None:
        w, it = self.writer, rec.iteration
        if w is None:
            return
        w.add_scalar("Train/mean_reward", rec.mean_reward, it)
        w.add_scalar("Train/mean_episode_length", rec.mean_episode_length, it)
        w.add_scalar("Perf/steps_per_s", rec.steps_per_s, it)
        w.add_scalar("Curriculum/reward_factor", rec.reward_curriculum, it)
        w.add_scalar("Curriculum/terrain_difficulty", rec.terrain_difficulty, it)
        for k, v in rec.terms.items():
            w.add_scalar(f"Reward/{k}", v, it)
        for k, v in rec.extra.items():
            if isinstance(v, (int, float)) and math.isfinite(v):
                w.add_scalar(f"Extra/{k}", v, it)

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
