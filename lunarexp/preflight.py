"""Checks that run before any work: everything a run (and every run it will trigger, such
as a soft run's rigid twin) needs from outside its config is there and usable.

Config values are checked by :func:`lunarexp.config.validate`; this module checks what the
values point to: the foot mesh file is read and validated, a SQLite database's folder
exists (:func:`check_database_folder`), the database is reached, whole (a corrupt or
truncated SQLite file is refused) and its schema accepted (a newer version is refused),
the results folder is writable, and a completed twin still has the checkpoint the
transfer starts from, readable and of the run's robot. A problem raises
:class:`InputError` naming the key, file or URL, so a soft run with a broken mesh fails
in seconds instead of after training its twin for hours.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from sqlalchemy.engine import Engine
from sqlalchemy.exc import SQLAlchemyError

from lunarexp.config import ConfigError, InputError, config_hash, validate
from lunarexp.config.schema import DEFAULT_RESULTS_DIR
from lunarexp.contact.model import is_granular
from lunarexp.db import RunRegistry, open_db
from lunarexp.db.location import display_url, sqlite_file
from lunarexp.db.migrations import SchemaError
from lunarexp.train.curriculum import schedule_from_config


def open_database(url: str) -> Engine:
    """``db.open_db(url)``, with an unreachable server, a bad URL or a foreign schema
    reported as :class:`InputError` naming ``db.url``."""
    try:
        return open_db(url)
    except (SQLAlchemyError, SchemaError, ValueError, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"db.url={display_url(url)}: cannot open the database: {first}") from exc


def check_database_folder(db) -> None:
    """The folder of a SQLite ``db.url`` (``db`` is the config's ``db`` section) exists, or
    is created: with ``db.create_dirs``, or when it is the default ``results/``. Any other
    missing folder is refused, naming it: a mistyped path would otherwise start a new,
    empty database and retrain everything. A server URL is not checked here."""
    url = str(db.url)
    try:
        path = sqlite_file(url)
    except ValueError as exc:
        raise InputError(f"db.url={display_url(url)}: {exc}") from exc
    if path is None or path.parent.is_dir():
        return
    if not (db.create_dirs or path.parent == Path(DEFAULT_RESULTS_DIR)):
        raise InputError(
            f"db.url={display_url(url)}: folder {path.parent} does not exist (a mistyped "
            "path would start a new, empty database); create it, or set db.create_dirs=true"
        )
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"db.url={display_url(url)}: cannot create folder {path.parent} ({exc.strerror or exc})"
        ) from exc


def check_results_dir(results_dir: str | Path) -> None:
    """``results_dir`` exists (created if need be) and a file can be written in it."""
    root = Path(str(results_dir))
    try:
        (root / "runs").mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=root / "runs", prefix=".write-check-"):
            pass
    except OSError as exc:
        raise InputError(f"results_dir={root}: not writable ({exc.strerror or exc})") from exc


def check_foot_mesh(cfg) -> None:
    """The configured foot mesh of a granular contact model loads and passes validation."""
    if not is_granular(cfg) or not cfg.contact.foot_mesh:
        return
    # Here, not at the top (as in check_twin_checkpoint): the mesh code loads trimesh and
    # numba, the checkpoints torch; the checks before them must stay quick.
    from lunarexp.contact.foot_mesh import FootMeshError
    from lunarexp.contact.soft import foot_mesh_from_config

    try:
        foot_mesh_from_config(cfg.contact, float(cfg.robot.foot_radius_m))
    except (FootMeshError, OSError) as exc:
        raise InputError(f"contact.foot_mesh: {exc}") from exc


def check_schedule(cfg) -> None:
    """The run's iteration plan holds together (a soil phase that counts on from its twin
    must not end before the twin's count starts it)."""
    try:
        schedule_from_config(cfg)
    except ValueError as exc:
        raise ConfigError(f"invalid lunarexp config: {exc}") from exc


def check_twin_checkpoint(cfg, twin_cfg, engine: Engine) -> None:
    """A completed twin (served from the database) still has the checkpoint that the soft
    run transfers from, readable and of the soft run's robot and rates; a twin still to be
    trained is not checked here."""
    from lunarexp.train.checkpoints import (
        CheckpointError,
        check_interface,
        checkpoint_path,
        policy_interface,
        read_checkpoint,
    )

    schedule = schedule_from_config(cfg)
    twin = RunRegistry(engine).find(config_hash(twin_cfg))
    if twin is None or twin.status != "completed" or bool(twin_cfg.force):
        return
    path = checkpoint_path(twin.artifact_dir, schedule.transfer_iteration)
    if not path.is_file():
        raise InputError(
            f"rigid twin run {twin.id} is completed but its checkpoint at iteration "
            f"{schedule.transfer_iteration} is missing ({path}); restore {twin.artifact_dir} "
            "or retrain the twin (the same overrides with contact=rigid force=true)"
        )
    try:
        check_interface(read_checkpoint(path), path, policy_interface(cfg))
    except CheckpointError as exc:
        raise InputError(
            f"rigid twin run {twin.id}: {exc}; restore it or retrain the twin (the same "
            "overrides with contact=rigid force=true)"
        ) from exc


def preflight(cfg, twin_cfg=None, engine: Engine | None = None) -> Engine:
    """Check ``cfg`` and its twin ``twin_cfg`` (None for a run with no twin) before any
    work; returns the opened database engine (``engine`` if one was given)."""
    validate(cfg)
    check_schedule(cfg)
    check_foot_mesh(cfg)
    if engine is None:  # before results_dir is created: it may be the database's folder
        check_database_folder(cfg.db)
    check_results_dir(cfg.results_dir)
    if twin_cfg is not None:
        validate(twin_cfg)
        check_results_dir(twin_cfg.results_dir)
    engine = engine or open_database(str(cfg.db.url))
    if twin_cfg is not None:
        check_twin_checkpoint(cfg, twin_cfg, engine)
    return engine
