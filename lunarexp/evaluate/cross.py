"""Evaluating a stored policy on any ground: the run's own config, plus overrides.

The evaluation config is the stored run's resolved config (``runs.config``) with each
override applied at its key: ``contact=soft`` replaces the whole ``contact`` section by
that preset, ``contact.zeta=2e6`` one value, ``eval.terrain_difficulty=0.5``,
``eval.friction=0.6``, ``scale.eval_traversals=10`` and so on; everything else is the
run's. It is validated like a run's, and it is refused when it changes what the policy
was trained to see and do (:data:`POLICY_INTERFACE`), or sets training-only keys that
an evaluation ignores. The evaluation is registered in ``evaluations``
(:class:`lunarexp.db.evaluations.EvaluationRegistry`): a completed one is served from the
database, a running one elsewhere is waited for, an unfinished one is redone.

The observation layout itself is fixed in code (``lunarexp.envs.quadruped_env``: 66
values, ``POLICY_OBS_DIM``, 3 more with ``env.policy_sees_base_linvel``, 2 more with the
gait clock), so the config keys that change what the policy sees or does are the body it
was trained on (``robot``: joint set, link lengths, default pose, limits, PD gains; q,
qdot and the joint targets are in its terms), the control rate (``env.control_hz``: the
spacing of the angular-velocity history and how long an action is held), the action scale
(``env.action_scale``) and whether it sees the base linear velocity.
"""

from __future__ import annotations

from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import DictConfig, OmegaConf

from lunarexp.config import compose, config_hash, to_container, validate
from lunarexp.config.schema import RUN_IRRELEVANT_KEYS, TRAINING_ONLY_KEYS
from lunarexp.db.evaluations import EvaluationRecord, EvaluationRegistry
from lunarexp.envs import make_env
from lunarexp.evaluate.traversals import evaluate_run
from lunarexp.preflight import InputError
from lunarexp.signals import as_interrupted, during, stop_signals_raise
from lunarexp.stored_run import load_actor, load_run
from lunarexp.train.checkpoints import POLICY_INTERFACE, CheckpointError, latest_checkpoint

TRAINING_ONLY: dict[str, str] = TRAINING_ONLY_KEYS
"""Config sections (or single keys) that only training reads: an override there would
change the evaluation's hash and nothing else (declared in the schema)."""


def override_keys(overrides: list[str]) -> list[str]:
    """The config key (or group) each Hydra override sets, in order. Appending (``+key``)
    and deleting (``~key``) are refused: the evaluation config has the schema's keys."""
    keys = []
    for override in OverridesParser.create().parse_overrides(list(overrides)):
        if override.is_add() or override.is_force_add() or override.is_delete():
            raise InputError(
                f"{override.input_line}: an evaluation override sets an existing "
                "key or group (key=value), it does not add or delete one"
            )
        keys.append(override.key_or_group)
    return keys


def evaluation_config(
    run_cfg: DictConfig, overrides: list[str], composed: DictConfig | None = None
) -> DictConfig:
    """The run's config with ``overrides`` applied at their keys, validated.

    ``composed`` is the default config composed with the same overrides (a Hydra job's
    config; composed here when None): each override's key is copied from it, so a group
    override brings its whole preset and a value override one value, as Hydra resolves
    them. Raises :class:`InputError` for a key that changes the policy's interface or only
    matters to training, ``ConfigError`` for an invalid value.
    """
    keys = override_keys(overrides)
    for key in keys:
        _refuse_training_only(key)
    if composed is None:
        composed = compose(list(overrides), validate_config=False)
    ecfg = OmegaConf.merge(run_cfg, {})
    for key in keys:
        OmegaConf.update(ecfg, key, OmegaConf.select(composed, key), merge=False)
    # How this process runs (threads, progress bars) is this invocation's, not the run's.
    ecfg.runtime = composed.runtime
    # A physics group override keeps the rate the policy was trained at.
    ecfg.physics.train_rate_fraction = run_cfg.physics.get("train_rate_fraction", 1.0)
    OmegaConf.set_struct(ecfg, True)
    validate(ecfg)
    for key, what in POLICY_INTERFACE.items():
        before, after = OmegaConf.select(run_cfg, key), OmegaConf.select(ecfg, key)
        if _plain(before) != _plain(after):
            raise InputError(
                f"{_first_difference(key, before, after)}: an evaluation may not "
                f"change {what}; evaluate a policy trained with it instead"
            )
    return ecfg


def _refuse_training_only(key: str) -> None:
    for owned, what in TRAINING_ONLY.items():
        if key == owned or key.startswith(owned + "."):
            raise InputError(f"{key}: {what}; an evaluation keeps the run's")


def _plain(node):
    return (
        OmegaConf.to_container(node, resolve=True, enum_to_str=True)
        if OmegaConf.is_config(node)
        else node
    )


def _first_difference(key: str, before, after) -> str:
    """``key.sub=old -> new`` for the first differing leaf under ``key``."""
    before, after = _plain(before), _plain(after)
    if isinstance(before, dict) and isinstance(after, dict):
        for sub in before:
            if before[sub] != after.get(sub):
                return _first_difference(f"{key}.{sub}", before[sub], after.get(sub))
    return f"{key}={after} (the policy's run has {before})"


def usable_policy(run) -> None:
    """Raise :class:`InputError` unless stored run ``run`` (a StoredRun) has a final policy:
    completed, with a checkpoint on disk."""
    if run.status != "completed":
        raise InputError(
            f"run {run.id} is {run.status}, not completed: its checkpoints are "
            "not its final policy (finish it with lunarexp first)"
        )
    if latest_checkpoint(run.artifact_dir) is None:
        raise InputError(
            f"run {run.id} has no checkpoint under "
            f"{run.artifact_dir / 'checkpoints'} (artifacts moved or deleted?)"
        )


def _load_policy(run):
    """(actor, total mass in kg) of a stored run; an unreadable checkpoint is an
    :class:`InputError`."""
    try:
        actor, _ = load_actor(run)
    except CheckpointError:
        raise  # torn, or of another interface: its one line names the file
    except Exception as exc:  # torch.load and rsl-rl raise many kinds for a bad file
        raise InputError(
            f"run {run.id}: its checkpoint cannot be loaded "
            f"({type(exc).__name__}: {exc})".splitlines()[0]
        ) from exc
    return actor, float(make_env(run.cfg, num_envs=1).total_mass_kg)


def _say(msg: str) -> None:
    print(f"[lunarexp-eval] {msg}", flush=True)


def evaluate_stored_policy(
    engine,
    run_id: int,
    overrides: list[str],
    *,
    composed: DictConfig | None = None,
    force: bool = False,
    progress: bool = True,
    poll_s: float = 2.0,
) -> EvaluationRecord:
    """Evaluate the policy of stored run ``run_id`` under its config plus ``overrides``
    (or serve the evaluation from the database); returns its ``evaluations`` row.

    Raises :class:`InputError` for a run that is absent or has no usable policy and for
    a refused override (:func:`evaluation_config`), before anything is registered.
    """
    try:
        run = load_run(engine, run_id)
    except LookupError as exc:
        raise InputError(f"--run {run_id}: {exc}") from exc
    usable_policy(run)
    ecfg = evaluation_config(run.cfg, overrides, composed)
    h, contact = config_hash(ecfg), str(ecfg.contact.name)
    # Recorded: the overrides that make the evaluation what it is (not db, force, threads).
    recorded = [
        o
        for o, key in zip(overrides, override_keys(overrides), strict=True)
        if key.split(".", 1)[0] not in RUN_IRRELEVANT_KEYS
    ]
    registry = EvaluationRegistry(engine)
    what = f"run {run.id}'s policy ({run.contact}) on {contact} {recorded}"
    found = registry.find(run.id, h)
    policy = None
    if found is None or found.status != "completed" or force:
        policy, mass_kg = _load_policy(run)
    while True:
        res = registry.resolve(run.id, h, to_container(ecfg), contact, recorded, force=force)
        ev = res.record
        if res.action == "cached":
            _say(
                f"cached: evaluation {ev.id}, {what}, hash {h[:10]}, completed "
                f"{ev.finished_at:%Y-%m-%d %H:%M}; nothing recomputed"
            )
            return ev
        if res.action != "wait":
            break
        _say(f"waiting for evaluation {ev.id} ({what}): running in process {ev.pid} on {ev.host}")
        registry.wait_for(ev.id, poll_s=poll_s)
        force = False  # what we waited for is the fresh result
    if policy is None:
        policy, mass_kg = _load_policy(run)
    verb = "redoing" if res.action == "resume" else "starting"
    try:
        with (
            registry.claimed(ev.id),
            stop_signals_raise(),
            during(f"evaluation {ev.id} of run {run.id}'s policy"),
        ):
            _say(f"{verb} evaluation {ev.id}: {what}, hash {h[:10]}")
            evaluate_run(
                ecfg, policy, engine, run.id, mass_kg, progress=progress, evaluation_id=ev.id
            )
    except KeyboardInterrupt as exc:  # SIGINT, SIGTERM: at any stage, never a failure
        stop = as_interrupted(exc)
        _say(f"evaluation {ev.id}: {stop}; its rollouts are deleted, run it again to redo")
        raise
    except BaseException as exc:
        _say(f"evaluation {ev.id} failed: {type(exc).__name__}: {exc}")
        raise
    _say(f"evaluation {ev.id} completed")
    return registry.get(ev.id)
