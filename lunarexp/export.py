"""The trained actor of a stored run: loaded from its checkpoint, exported to ONNX or TorchScript.

A run is rebuilt from its database row alone: ``runs.config`` (the full resolved config,
merged onto the schema) and the latest checkpoint in ``runs.artifact_dir``.

An export is the deterministic actor with its observation normaliser inside, as
``runner.get_inference_policy()`` computes it: input the raw ``policy`` observation
(float32, shape (batch, 66), layout in ``lunarexp.envs.quadruped_env``), output the 12
actions (the Gaussian's mean; joint targets are ``env.action_scale x a + q_default``).
"""

from __future__ import annotations

import inspect
import warnings
from dataclasses import dataclass
from pathlib import Path

import torch
from omegaconf import DictConfig, OmegaConf

FORMATS = ("onnx", "jit")
SUFFIX = {"onnx": ".onnx", "jit": ".pt"}
OBS_DIM = 66
NUM_ACTIONS = 12


@dataclass(frozen=True)
class StoredRun:
    """A runs row with its config rebuilt as a typed DictConfig."""

    id: int
    contact: str
    status: str
    cfg: DictConfig
    artifact_dir: Path
    code_version: str | None


def run_config(config_json: dict) -> DictConfig:
    """The typed config of a stored run (``runs.config`` merged onto the schema)."""
    from lunarexp.config import Config

    cfg = OmegaConf.merge(OmegaConf.structured(Config), config_json)
    OmegaConf.set_struct(cfg, True)
    return cfg


def load_run(engine, run_id: int) -> StoredRun:
    """The run ``run_id``; LookupError when the database has no such run."""
    from sqlalchemy import select

    from lunarexp.db import Run

    with engine.connect() as conn:
        row = conn.execute(select(Run).where(Run.id == int(run_id))).first()
    if row is None:
        raise LookupError(f"no run {run_id} in the database")
    return StoredRun(id=row.id, contact=row.contact, status=row.status,
                     cfg=run_config(row.config), artifact_dir=Path(row.artifact_dir or ""),
                     code_version=row.code_version)


def load_actor(run: StoredRun):
    """(deterministic actor, checkpoint path) of a run's latest checkpoint.

    The actor is rsl-rl's MLPModel in eval mode, observation normaliser included; its
    runner is built around a one-environment env of the run's config (rsl-rl reads the
    observation shapes from it).
    """
    from lunarexp.envs import make_env
    from lunarexp.train.checkpoints import latest_checkpoint, load_checkpoint
    from lunarexp.train.trainer import make_runner

    found = latest_checkpoint(run.artifact_dir)
    if found is None:
        raise FileNotFoundError(
            f"run {run.id} has no checkpoint under {run.artifact_dir / 'checkpoints'}")
    _, path = found
    runner = make_runner(make_env(run.cfg, num_envs=1), run.cfg)
    load_checkpoint(runner, path)
    return runner.get_inference_policy(), path


def export_actor(actor, path: str | Path, fmt: str) -> Path:
    """Write ``actor`` (an rsl-rl MLPModel) as ONNX (input "obs", output "actions", any
    batch size) or TorchScript; returns the path."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: expected one of {FORMATS}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "jit":
        module = torch.jit.script(actor.as_jit().to("cpu").eval())
        module.save(str(path))
        return path
    module = _onnx_module(actor).to("cpu").eval()
    # The TorchScript-based exporter (deprecated since torch 2.9, present in the pinned
    # torch < 2.15): for this MLP it gives the same graph as the dynamo exporter in 0.3 s
    # instead of 6 s, without the dynamo exporter's console noise. Both measured to agree
    # with the torch actor to 3e-7.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        torch.onnx.export(
            module, (torch.zeros(1, OBS_DIM),), str(path), dynamo=False, export_params=True,
            opset_version=18, input_names=["obs"], output_names=["actions"],
            dynamic_axes={"obs": {0: "batch"}, "actions": {0: "batch"}},
        )
    return path


def _onnx_module(actor) -> torch.nn.Module:
    """``actor.as_onnx()`` across rsl-rl-lib 5.x: 5.5.1 requires a ``verbose`` argument,
    5.5.2 takes none."""
    if "verbose" in inspect.signature(actor.as_onnx).parameters:
        return actor.as_onnx(verbose=False)
    return actor.as_onnx()


def default_export_path(run: StoredRun, fmt: str) -> Path:
    return run.artifact_dir / "export" / f"policy_run{run.id}{SUFFIX[fmt]}"
