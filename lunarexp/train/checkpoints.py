"""Checkpoint files ``model_<k>.pt`` (k = iterations completed) in a run's artifact folder.

Written to a temporary name and renamed, so a process killed mid-save (SIGKILL) never
leaves a truncated checkpoint that a resume would load.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import torch

_PATTERN = re.compile(r"^model_(\d+)\.pt$")


def checkpoint_path(folder: str | Path, iteration: int) -> Path:
    """``<folder>/checkpoints/model_<iteration>.pt``: the checkpoint after ``iteration`` completed
    iterations."""
    return Path(folder) / "checkpoints" / f"model_{iteration}.pt"


def save_checkpoint(runner, folder: str | Path, iteration: int, infos: dict) -> Path:
    """Save the runner's models, optimizer and observation normalisers after ``iteration``."""
    path = checkpoint_path(folder, iteration)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = runner.alg.save()
    state["iter"] = iteration
    state["infos"] = dict(infos, iteration=iteration)
    tmp = path.with_suffix(".pt.tmp")
    torch.save(state, tmp)
    os.replace(tmp, path)
    return path


def list_checkpoints(folder: str | Path) -> dict[int, Path]:
    """The checkpoints under ``folder``, keyed by completed iterations; {} when there are none."""
    d = Path(folder) / "checkpoints"
    if not d.is_dir():
        return {}
    found = {}
    for p in d.iterdir():
        m = _PATTERN.match(p.name)
        if m:
            found[int(m.group(1))] = p
    return found


def latest_checkpoint(folder: str | Path) -> tuple[int, Path] | None:
    """(iterations, path) of the checkpoint under ``folder`` with the most completed iterations;
    None without any."""
    found = list_checkpoints(folder)
    if not found:
        return None
    k = max(found)
    return k, found[k]


def load_checkpoint(runner, path: str | Path) -> dict:
    """Load models, optimizer and normalisers into the runner; returns the stored infos."""
    state = torch.load(path, weights_only=False, map_location="cpu")
    runner.alg.load(state, None, True)
    return state.get("infos") or {}
