"""Worker processes for the multi-process database tests (run as a script).

    python tests/db/db_workers.py <command> <url> [args...]

Each prints JSON lines on stdout. Commands that claim a run keep their process alive
until stdin closes, so the claim's owner is alive while the test looks at it.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from lunarexp.db import RunRegistry, make_engine, store_rollout, write_iteration


def say(**message) -> None:
    print(json.dumps(message), flush=True)


def wait_until(start_at: float) -> None:
    """Sleep until the wall-clock time ``start_at`` so all workers start together."""
    time.sleep(max(0.0, start_at - time.time()))


def joint_arrays(steps: int, joints: int = 12, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    n = steps * joints
    return {
        "step": np.repeat(np.arange(steps), joints),
        "joint": np.tile(np.array([f"j{i:02d}" for i in range(joints)]), steps),
        "joint_kind": np.tile(np.array(["yaw", "pitch", "knee"] * (joints // 3)), steps),
        "torque_nm": rng.normal(size=n),
        "qdot_rad_s": rng.normal(size=n),
        "power_mech_w": rng.normal(size=n),
        "power_loss_w": rng.random(n),
    }


def claim(url: str, config_hash: str, artifact_root: str, start_at: str = "0") -> None:
    engine = make_engine(url)
    wait_until(float(start_at))
    resolution = RunRegistry(engine).resolve(
        config_hash, {"worker": True}, "rigid", 0, False, Path(artifact_root)
    )
    say(action=resolution.action, run_id=resolution.record.id)
    sys.stdin.read()


def write(url: str, run_id: str, iterations: str, rollouts: str, steps: str, start_at: str) -> None:
    engine = make_engine(url)
    wait_until(float(start_at))
    for i in range(int(iterations)):
        write_iteration(
            engine,
            int(run_id),
            i,
            mean_reward=float(i),
            mean_episode_length=1.0,
            steps_per_s=1.0,
            iteration_time_s=1.0,
            reward_curriculum=0.5,
            terrain_difficulty=0.0,
            terms={"track": 1.0, "energy": -0.1},
            extra={"lr": 1e-3},
        )
        if i < int(rollouts):
            store_rollout(
                engine,
                {"run_id": int(run_id), "scenario": "slow", "index": i},
                joint_arrays(int(steps), seed=i),
            )
    say(done=True)


def big_rollout(url: str, run_id: str, steps: str) -> None:
    engine = make_engine(url)
    arrays = joint_arrays(int(steps))
    say(writing=True, rows=len(arrays["step"]))
    store_rollout(engine, {"run_id": int(run_id), "scenario": "slow", "index": 0}, arrays)
    say(done=True)


if __name__ == "__main__":
    command, *arguments = sys.argv[1:]
    {"claim": claim, "write": write, "big_rollout": big_rollout}[command](*arguments)
