"""One run, in order: registry check -> (rigid twin for a soft run) -> train -> evaluate -> store.

The database is the record. A completed config hash is served from it ("cached"); a run
another live process is working on is waited for; a failed or interrupted one resumes
from its last checkpoint. A soft run starts from its rigid twin's checkpoint at the
transfer iteration and counts on from there or from 0 (``curriculum.soft_count``); the
twin is the same config with the rigid contact preset, and is a run of its own (reused
when completed, waited for when running elsewhere, else trained).
"""

from __future__ import annotations

import shlex
import shutil
from pathlib import Path

from hydra.errors import MissingConfigException
from omegaconf import DictConfig, OmegaConf
from sqlalchemy import update

from lunarexp.config import compose, config_hash, to_container
from lunarexp.config.schema import GRANULAR_ONLY_KEYS, SOIL_SPEED_KEYS
from lunarexp.config.schema_world import training_physics_hz
from lunarexp.contact.model import trains_soil_phase
from lunarexp.db import DatabaseSink, RunRegistry, begin_write, location
from lunarexp.db.claims import failure_text
from lunarexp.db.evaluations import EvaluationRegistry
from lunarexp.db.location import display_url
from lunarexp.db.models import Run
from lunarexp.db.registry import RunRecord
from lunarexp.db.summary import home_headline
from lunarexp.db.writes import delete_rollouts
from lunarexp.evaluate.traversals import evaluate_run
from lunarexp.preflight import InputError, preflight
from lunarexp.signals import StopTraining, as_interrupted, during, stop_signals_raise
from lunarexp.train.checkpoints import checkpoint_path, latest_checkpoint
from lunarexp.train.curriculum import schedule_from_config
from lunarexp.train.trainer import Trainer


def twin_config(cfg: DictConfig) -> DictConfig:
    """The rigid twin of a soft config: the same config with the rigid contact preset, and
    the granular-only keys (``GRANULAR_ONLY_KEYS``; the twin reads the transfer
    iteration only to know which checkpoint to keep) at the values its scale preset gives
    them (``lunarexp contact=rigid scale=<its scale>``; the default config's for a scale
    that is no preset). Soft runs that differ only in those (a longer soil phase, a later
    transfer) so share one twin, the run ``lunarexp contact=rigid`` with their other
    overrides trains. The one exception: a transfer iteration at which that canonical twin
    keeps no checkpoint (not a multiple of ``ppo.save_interval``, not its own transfer
    iteration, not its last) stays in the twin, which then keeps one there. A soil phase
    on rigid ground (``curriculum.soil_phase_on_rigid``) has the same twin as the soft run
    of its config: the key is false there."""
    twin = OmegaConf.merge(cfg, {})
    try:
        default = compose(["contact=rigid", f"scale={cfg.scale.name}"], validate_config=False)
    except MissingConfigException:
        default = compose(["contact=rigid"], validate_config=False)
    twin.contact = default.contact
    needed = schedule_from_config(cfg).transfer_iteration
    soil_speed = SOIL_SPEED_KEYS if cfg.env.get("cmd_speed_soil_only") else ()
    for key in (*GRANULAR_ONLY_KEYS, *soil_speed):
        OmegaConf.update(twin, key, OmegaConf.select(default, key), merge=False)
    twin.curriculum.soil_phase_on_rigid = False
    canonical = schedule_from_config(twin)
    kept = {canonical.transfer_iteration, canonical.total_iterations}
    if needed not in kept and needed % int(twin.ppo.save_interval) != 0:
        twin.scale.transfer_iteration = needed
    return twin


def _needs_twin(cfg) -> bool:
    """A soil phase that trains (a soft run, or a rigid one with
    ``curriculum.soil_phase_on_rigid``) starts from its rigid twin's checkpoint."""
    schedule = schedule_from_config(cfg)
    return (
        trains_soil_phase(cfg) and schedule.total_iterations > 0 and schedule.transfer_iteration > 0
    )


def artifact_root(cfg) -> Path:
    """The folder of the run folders of ``cfg``'s database, under its ``results_dir``
    (:func:`lunarexp.db.location.artifact_root`)."""
    return location.artifact_root(cfg.results_dir, str(cfg.db.url))


def run_experiment(
    cfg: DictConfig,
    *,
    engine=None,
    study_name: str | None = None,
    trial_number: int | None = None,
    on_iteration=None,
) -> RunRecord:
    """Run (or serve from the database) the experiment ``cfg``; returns its runs row.

    ``on_iteration(iteration, row)`` is called after each training iteration of this run
    (not of a rigid twin trained on the way, nor of a cached run); raising
    :class:`lunarexp.train.trainer.StopTraining` from it ends the run as failed, with the
    exception's message as the error.
    """
    twin = twin_config(cfg) if _needs_twin(cfg) else None
    engine = preflight(cfg, twin, engine)
    registry = RunRegistry(engine)
    return _run(cfg, engine, registry, study_name, trial_number, on_iteration)


def _say(msg: str) -> None:
    print(f"[lunarexp] {msg}", flush=True)


def _run(
    cfg, engine, registry: RunRegistry, study_name=None, trial_number=None, on_iteration=None
) -> RunRecord:
    h = config_hash(cfg)
    force = bool(cfg.force)
    while True:
        res = registry.resolve(
            h,
            to_container(cfg),
            contact=str(cfg.contact.name),
            seed=int(cfg.seed),
            force=force,
            artifact_root=artifact_root(cfg),
            study_name=study_name,
            trial_number=trial_number,
            train_physics_hz=training_physics_hz(cfg),
        )
        run = res.record
        if res.action == "cached":
            _say(
                f"cached: run {run.id} ({cfg.contact.name}, seed {cfg.seed}, hash {h[:10]}) "
                f"completed {run.finished_at:%Y-%m-%d %H:%M}; nothing recomputed"
            )
            return run
        if res.action != "wait":
            break
        _say(
            f"waiting for run {run.id} ({cfg.contact.name}, seed {cfg.seed}): running in "
            f"process {run.pid} on {run.host}"
        )
        registry.wait_for(run.id)
        force = False  # what we waited for is the fresh result

    if res.action == "new":
        # A forced rerun reuses the row: its old artifacts must not be resumed from.
        for sub in ("checkpoints", "tensorboard"):
            shutil.rmtree(Path(run.artifact_dir) / sub, ignore_errors=True)
    verb = "resuming" if res.action == "resume" else "starting"
    _say(
        f"{verb} run {run.id} ({cfg.contact.name}, seed {cfg.seed}, hash {h[:10]}) "
        f"-> {run.artifact_dir}"
    )
    try:
        with registry.claimed(run.id, failure=_run_failure), stop_signals_raise():
            _require_shared_checkpoint(run, cfg)
            _train_and_evaluate(cfg, engine, registry, run, on_iteration)
    except StopTraining as exc:
        _say(f"run {run.id} stopped: {exc}")
        raise
    except KeyboardInterrupt as exc:  # SIGINT, SIGTERM: at any stage, never a failure
        _say(f"run {run.id}: {as_interrupted(exc)}; launch the same command again to resume")
        raise
    except BaseException as exc:
        _say(f"run {run.id} failed: {type(exc).__name__}: {exc}")
        raise
    headline = home_headline(engine, run.id)
    _say(
        f"run {run.id} completed"
        + (f": {headline}" if headline else "")
        + f"; tables: lunarexp-report --db {shlex.quote(display_url(str(cfg.db.url)))}"
    )
    return registry.get(run.id)


def _run_failure(exc: BaseException) -> str:
    """A run's error when it fails: a StopTraining's message, else :func:`failure_text`."""
    return f"stopped: {exc}" if isinstance(exc, StopTraining) else failure_text(exc)


def _require_shared_checkpoint(run: RunRecord, cfg) -> None:
    """A run resumed on this host must find the checkpoint its row records: another host
    may have written it. Its absence would silently restart training from iteration 0."""
    it = run.last_checkpoint_iteration
    if it is None or checkpoint_path(run.artifact_dir, it).is_file():
        return
    raise InputError(
        f"run {run.id} resumes from its checkpoint of iteration {it}, but "
        f"{checkpoint_path(run.artifact_dir, it)} is missing on host {run.host}: results_dir "
        f"({cfg.results_dir}) must be one shared folder, at the same path, on every host that "
        "runs or resumes jobs (checkpoints and TensorBoard logs live there; the database "
        "only points to them)"
    )


def _train_and_evaluate(
    cfg, engine, registry: RunRegistry, run: RunRecord, on_iteration=None
) -> None:
    schedule = schedule_from_config(cfg)
    init_ckpt, init_it = None, 0
    if _needs_twin(cfg):
        twin = _run(twin_config(cfg), engine, registry)
        transfer_it = schedule.transfer_iteration
        init_ckpt = checkpoint_path(twin.artifact_dir, transfer_it)
        if not init_ckpt.is_file():
            raise FileNotFoundError(
                f"rigid twin run {twin.id} has no checkpoint at iteration {transfer_it} "
                f"({init_ckpt})"
            )
        init_it = schedule.start_iteration
        with begin_write(engine) as conn:
            conn.execute(update(Run).where(Run.id == run.id).values(parent_run_id=twin.id))
        own = latest_checkpoint(run.artifact_dir)
        if own is None:
            _say(
                f"run {run.id}: transfer from rigid twin run {twin.id} at iteration "
                f"{transfer_it}, counting on from iteration {init_it}"
            )
        else:
            _say(
                f"run {run.id}: continues from its own checkpoint at iteration {own[0]} "
                f"(transferred from rigid twin run {twin.id} at iteration {transfer_it})"
            )

    with during(f"training of run {run.id}"):
        trainer = Trainer(
            cfg,
            run.artifact_dir,
            sinks=[DatabaseSink(engine, run.id)],
            on_checkpoint=lambda it: registry.set_checkpoint(run.id, it),
            on_iteration=on_iteration,
            say=lambda line: _say(f"run {run.id}: {line}"),
        )
        result = trainer.train(init_ckpt, init_it)
    if result.wall_s > 0:
        done = result.iterations - result.start_iteration
        span = (
            f", iterations {result.start_iteration}-{result.iterations}"
            if result.start_iteration
            else ""
        )
        _say(
            f"run {run.id}: trained {done} iterations{span} in {result.wall_s:.0f} s "
            f"({result.steps_per_s:.0f} env steps/s)"
        )

    # The run's home evaluation (its own ground, no overrides). An evaluation cut short
    # leaves only whole rollouts; a resume evaluates afresh.
    with during(f"evaluation of run {run.id}"):
        with begin_write(engine) as conn:
            delete_rollouts(conn, run.id)
        evaluations = EvaluationRegistry(engine)
        home = evaluations.claim_home(run.id, run.config_hash, run.config, run.contact)
        with evaluations.claimed(home.id, failure=lambda exc: f"{type(exc).__name__}: {exc}"):
            _say(f"run {run.id}: evaluating (home evaluation {home.id})")
            evaluate_run(
                cfg,
                result.policy,
                engine,
                run.id,
                result.mass_kg,
                progress=bool(cfg.runtime.progress),
                evaluation_id=home.id,
            )
