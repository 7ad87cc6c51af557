"""Checkpoint files ``model_<k>.pt`` (k = iterations completed) in a run's artifact folder.

A checkpoint is written to ``model_<k>.pt.tmp``, flushed to disk (fsync), renamed over
``model_<k>.pt`` and the folder's entry flushed too: a process killed mid-save (SIGKILL)
leaves at worst a torn ``.tmp`` that nothing reads, and a machine that loses power after
the rename finds the whole file. A torn ``model_<k>.pt`` can still come from outside
(a copy cut short, a full disk on another host of a shared folder): it is
:class:`TornCheckpointError`, and a resume skips it for the newest readable one
(:func:`readable_checkpoints`).

Each checkpoint records the policy's interface (:func:`policy_interface`: the config keys
of :data:`POLICY_INTERFACE` and the observation and action widths); loading it into a
runner of another robot or observation layout is :class:`InterfaceMismatchError`, one line
naming the file and the first difference, instead of a half-loaded network or a torch
shape error.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf

from lunarexp.config import InputError
from lunarexp.config.schema import POLICY_INTERFACE_KEYS

_PATTERN = re.compile(r"^model_(\d+)\.pt$")
_REQUIRED_KEYS = ("actor_state_dict", "critic_state_dict", "optimizer_state_dict")

POLICY_INTERFACE: dict[str, str] = POLICY_INTERFACE_KEYS
"""Config keys (a section, or one key) that define what a policy sees and does: an
evaluation may not change them (:mod:`lunarexp.evaluate.cross`), and a checkpoint records
them (:func:`policy_interface`). Declared in the schema (lunarexp.config.roles)."""


class CheckpointError(InputError):
    """A checkpoint file that cannot be used; the message (one line) names the file."""


class TornCheckpointError(CheckpointError):
    """A checkpoint file that cannot be read: truncated mid-write, empty, or not one."""


class InterfaceMismatchError(CheckpointError):
    """A readable checkpoint of a policy with another interface (robot, rates, observation
    or action layout) than the runner it is loaded into."""


def checkpoint_path(folder: str | Path, iteration: int) -> Path:
    """``<folder>/checkpoints/model_<iteration>.pt``: the checkpoint after ``iteration`` completed
    iterations."""
    return Path(folder) / "checkpoints" / f"model_{iteration}.pt"


def policy_interface(cfg, observations: Mapping[str, Any] | None = None, num_actions=None) -> dict:
    """What a policy of ``cfg`` sees and does: the :data:`POLICY_INTERFACE` keys' values
    and, where given, the width of each observation group (``observations``: name ->
    tensor, last axis the features) and the number of actions."""
    interface: dict[str, Any] = {
        key: _plain(OmegaConf.select(cfg, key)) for key in POLICY_INTERFACE
    }
    if observations is not None:
        interface["observations"] = {
            str(name): int(value.shape[-1]) for name, value in observations.items()
        }
    if num_actions is not None:
        interface["actions"] = int(num_actions)
    return interface


def _plain(node):
    return (
        OmegaConf.to_container(node, resolve=True, enum_to_str=True)
        if OmegaConf.is_config(node)
        else node
    )


def interface_difference(stored: Mapping[str, Any], current: Mapping[str, Any]) -> str | None:
    """The first difference between two :func:`policy_interface` records, as
    ``key=current (the checkpoint has stored)``, or None. Only keys both records have are
    compared, at every level: a key added to the robot's schema since the checkpoint was
    written is not a difference."""
    for key in stored:
        if key not in current:
            continue
        before, after = stored[key], current[key]
        if isinstance(before, Mapping) and isinstance(after, Mapping):
            inner = interface_difference(before, after)
            if inner is not None:
                return f"{key}.{inner}"
        elif before != after:
            return f"{key}={after} (the checkpoint has {before})"
    return None


def save_checkpoint(runner, folder: str | Path, iteration: int, infos: dict) -> Path:
    """Save the runner's models, optimizer and observation normalisers after ``iteration``
    (atomically: module docstring)."""
    path = checkpoint_path(folder, iteration)
    path.parent.mkdir(parents=True, exist_ok=True)
    state = runner.alg.save()
    state["iter"] = iteration
    state["infos"] = dict(infos, iteration=iteration)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save(state, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_folder(path.parent)
    return path


def _fsync_folder(folder: Path) -> None:
    """Flush a folder's entries (the rename) to disk, where the platform allows it."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some filesystems (and platforms) cannot fsync a folder
    finally:
        os.close(fd)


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


def read_checkpoint(path: str | Path) -> dict:
    """The stored state of a checkpoint file; :class:`TornCheckpointError` naming the file
    when it cannot be read or lacks the models."""
    try:
        state = torch.load(path, weights_only=False, map_location="cpu")
    except Exception as exc:  # torch raises many kinds for a cut or foreign file
        raise TornCheckpointError(
            f"checkpoint {path} is unreadable (torn, truncated or not a checkpoint: "
            f"{_first_line(exc)})"
        ) from exc
    if not isinstance(state, dict) or any(key not in state for key in _REQUIRED_KEYS):
        raise TornCheckpointError(f"checkpoint {path} is not a lunarexp checkpoint (no models)")
    return state


def readable_checkpoints(
    folder: str | Path,
) -> Iterator[tuple[int, Path, dict | TornCheckpointError]]:
    """The checkpoints under ``folder``, newest first, each as (iterations, path, its state
    or the :class:`TornCheckpointError` reading it raised): a resume takes the first
    state, and says which files it skipped."""
    found = list_checkpoints(folder)
    for k in sorted(found, reverse=True):
        try:
            yield k, found[k], read_checkpoint(found[k])
        except TornCheckpointError as exc:
            yield k, found[k], exc


def check_interface(
    state: Mapping[str, Any], path: str | Path, interface: Mapping[str, Any]
) -> None:
    """:class:`InterfaceMismatchError` naming ``path`` when the checkpoint ``state`` was
    written for another policy interface than ``interface`` (:func:`policy_interface`);
    a checkpoint written before interfaces were recorded passes (its tensors' shapes are
    still checked on loading)."""
    stored = (state.get("infos") or {}).get("interface")
    if not stored:
        return
    difference = interface_difference(stored, interface)
    if difference is not None:
        raise InterfaceMismatchError(
            f"checkpoint {path} holds a policy of another robot or observation layout: {difference}"
        )


def load_checkpoint(
    runner, path: str | Path, interface: Mapping[str, Any] | None = None, state=None
) -> dict:
    """Load models, optimizer and normalisers into the runner; returns the stored infos.

    ``state`` is the file's content where the caller has read it already
    (:func:`readable_checkpoints`). With ``interface`` (:func:`policy_interface` of the
    runner's config and env) a checkpoint of another interface is refused; tensors of
    other shapes than the runner's are refused in any case. Both are
    :class:`InterfaceMismatchError`, an unreadable file :class:`TornCheckpointError`."""
    state = read_checkpoint(path) if state is None else state
    if interface is not None:
        check_interface(state, path, interface)
    own = runner.alg.save()
    for name in ("actor", "critic"):
        _check_shapes(path, name, state[f"{name}_state_dict"], own[f"{name}_state_dict"])
    runner.alg.load(state, None, True)
    return state.get("infos") or {}


def _check_shapes(path, name: str, stored: Mapping[str, Any], own: Mapping[str, Any]) -> None:
    if set(stored) != set(own):
        missing, extra = sorted(set(own) - set(stored)), sorted(set(stored) - set(own))
        raise InterfaceMismatchError(
            f"checkpoint {path}: its {name} network has other layers than this run's "
            f"(missing {missing[:3]}, unexpected {extra[:3]})"
        )
    for key, tensor in own.items():
        theirs = tuple(stored[key].shape)
        if theirs != tuple(tensor.shape):
            raise InterfaceMismatchError(
                f"checkpoint {path}: its {name} tensor {key} has shape {theirs}, this run's "
                f"{tuple(tensor.shape)} (a policy of another observation layout, action set "
                "or network size)"
            )


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__
