"""A stored run and its trained actor, rebuilt from the run's database row alone.

``runs.config`` holds the full resolved config (merged back onto the schema here), and
``runs.artifact_dir`` the checkpoints; the latest checkpoint is the run's actor.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from omegaconf import DictConfig, OmegaConf
from sqlalchemy import select

from lunarexp.config import Config
from lunarexp.db import Run
from lunarexp.envs import make_env
from lunarexp.train.checkpoints import latest_checkpoint, load_checkpoint, policy_interface
from lunarexp.train.trainer import make_runner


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
    """The typed config of a stored run (``runs.config`` merged onto the schema).

    Keys the schema no longer has are left out: they were dropped because nothing read
    them, so a run recorded before still loads (a key that mattered would show in the
    replay's fidelity check)."""
    schema = OmegaConf.structured(Config)
    cfg = OmegaConf.merge(schema, _schema_keys(schema, config_json))
    OmegaConf.set_struct(cfg, True)
    return cfg


def _schema_keys(schema: DictConfig, data: dict) -> dict:
    """``data`` without the keys a schema dataclass does not declare, at every level (maps
    such as ``reward.weights`` keep all their keys)."""
    declared = dataclasses.is_dataclass(OmegaConf.get_type(schema))
    kept = {}
    for key, value in data.items():
        if declared and key not in schema:
            continue
        node = schema._get_node(key) if key in schema else None
        if isinstance(value, dict) and isinstance(node, DictConfig):
            value = _schema_keys(node, value)
        kept[key] = value
    return kept


def load_run(engine, run_id: int) -> StoredRun:
    """The run ``run_id``; LookupError when the database has no such run."""
    with engine.connect() as conn:
        row = conn.execute(select(Run).where(Run.id == int(run_id))).first()
    if row is None:
        raise LookupError(f"no run {run_id} in the database")
    return StoredRun(
        id=row.id,
        contact=row.contact,
        status=row.status,
        cfg=run_config(row.config),
        artifact_dir=Path(row.artifact_dir or ""),
        code_version=row.code_version,
    )


def load_actor(run: StoredRun):
    """(deterministic actor, checkpoint path) of a run's latest checkpoint.

    The actor is rsl-rl's MLPModel in eval mode, observation normaliser included; its
    runner is built around a one-environment env of the run's config (rsl-rl reads the
    observation shapes from it). The latest checkpoint is the run's policy: a torn one, or
    one of another robot or observation layout, is a
    :class:`lunarexp.train.checkpoints.CheckpointError` naming the file, never a silent
    fall-back to an earlier policy.
    """
    found = latest_checkpoint(run.artifact_dir)
    if found is None:
        raise FileNotFoundError(
            f"run {run.id} has no checkpoint under {run.artifact_dir / 'checkpoints'}"
        )
    _, path = found
    env = make_env(run.cfg, num_envs=1)
    runner = make_runner(env, run.cfg)
    load_checkpoint(
        runner, path, policy_interface(run.cfg, env.get_observations(), env.num_actions)
    )
    return runner.get_inference_policy(), path
