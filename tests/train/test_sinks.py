"""Per-iteration bookkeeping (episode statistics, records, sinks) and the trainer's
non-finite check."""

from __future__ import annotations

import pytest
import torch

from lunarexp.config import compose
from lunarexp.train.sinks import EpisodeStats, IterationRecord
from lunarexp.train.trainer import NonFiniteError, Trainer


def test_episode_stats_by_hand():
    stats = EpisodeStats(num_envs=2)
    stats.begin_iteration()
    stats.step(torch.tensor([1.0, 2.0]), torch.tensor([0, 0]), {"/reward/a": 0.5})
    stats.step(torch.tensor([1.0, 2.0]), torch.tensor([1, 0]), {"/reward/a": 1.5})
    # env 0 finished an episode of 2 steps with return 2; env 1 runs on (return 4 so far).
    assert list(stats.rewards) == [2.0] and list(stats.lengths) == [2.0]
    assert stats.mean_reward == 2.0 and stats.mean_length == 2.0
    assert stats.terms() == {"a": 1.0}
    stats.begin_iteration()
    assert stats.terms() == {} and stats.total("/reward/a") == 0.0


def test_before_any_episode_ends_the_running_means_are_reported():
    stats = EpisodeStats(num_envs=2)
    stats.step(torch.tensor([1.0, 3.0]), torch.tensor([0, 0]), {})
    assert stats.mean_reward == 2.0 and stats.mean_length == 1.0


class _ListSink:
    def __init__(self):
        self.events = []

    def start(self, start_iteration, total_iterations):
        self.events.append(("start", start_iteration, total_iterations))

    def record(self, rec: IterationRecord):
        self.events.append(("record", rec.iteration, sorted(rec.row())))

    def close(self):
        self.events.append(("close",))


TINY = ["scale=smoke", "scale.num_envs=4", "ppo.num_steps_per_env=4", "runtime.progress=false"]


def test_trainer_hands_every_iteration_to_its_sinks(tmp_path):
    cfg = compose([*TINY, "scale.iterations=2"])
    sink = _ListSink()
    Trainer(cfg, tmp_path, sinks=[sink]).train()
    columns = [
        "extra",
        "mean_episode_length",
        "mean_reward",
        "iteration_time_s",
        "reward_curriculum",
        "steps_per_s",
        "terms",
        "terrain_difficulty",
    ]
    assert sink.events == [
        ("start", 0, 2),
        ("record", 1, sorted(columns)),
        ("record", 2, sorted(columns)),
        ("close",),
    ]


def test_a_nan_reward_stops_training_naming_it(tmp_path, monkeypatch):
    from lunarexp.envs.quadruped_env import QuadrupedEnv

    step = QuadrupedEnv.step

    def nan_rewards(self, actions):
        obs, rewards, dones, extras = step(self, actions)
        rewards[0] = float("nan")
        return obs, rewards, dones, extras

    monkeypatch.setattr(QuadrupedEnv, "step", nan_rewards)
    cfg = compose([*TINY, "scale.iterations=2"])
    sink = _ListSink()
    with pytest.raises(NonFiniteError, match="iteration 1: non-finite rewards"):
        Trainer(cfg, tmp_path, sinks=[sink]).train()
    assert sink.events[-1] == ("close",) and not any(e[0] == "record" for e in sink.events)
