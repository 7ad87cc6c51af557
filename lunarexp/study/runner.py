"""Training and evaluating a study: every planned run, then every evaluation cell.

Both steps go through the framework's own claims (:mod:`lunarexp.db.registry`,
:mod:`lunarexp.db.evaluations`): a completed run or evaluation is served from the
database, one another live process holds is waited for, one left unfinished by a killed
process is taken over (a run resumes from its last checkpoint, an evaluation is redone).
So the step is safe to repeat and to run in several processes at once (e.g. one per
seed: ``seeds=[10]``, ``seeds=[11]``, ...). A run or evaluation that fails is reported
and the others go on; SIGINT / SIGTERM stop the step (exit 130; run it again to resume).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from sqlalchemy import Engine

from lunarexp.config import compose
from lunarexp.db import RunRegistry
from lunarexp.evaluate.cross import evaluate_stored_policy
from lunarexp.pipeline import run_experiment
from lunarexp.study.definition import PlannedRun, StudyConfig, arm_seeds, evaluation_cells


@dataclass
class StepResult:
    """What one step did: how many items it looked at and which failed (with why)."""

    items: int = 0
    failures: list[str] = field(default_factory=list)


def train(
    planned: list[PlannedRun], engine: Engine, say: Callable[[str], None] = print
) -> StepResult:
    """Run (or serve from the database) every planned run, in order."""
    result = StepResult()
    for item in planned:
        result.items += 1
        what = f"{item.arm}, seed {item.seed} (hash {item.config_hash[:10]})"
        say(what)
        try:
            run = run_experiment(item.cfg, engine=engine)
        except Exception as exc:  # one failed run must not stop the others
            result.failures.append(f"{item.arm} seed {item.seed}: {_first_line(exc)}")
            say(f"{what}: failed ({result.failures[-1]})")
            continue
        say(f"{what}: run {run.id} {run.status}")
    return result


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0] if text else ''}"


def evaluate(
    study: StudyConfig,
    planned: list[PlannedRun],
    engine: Engine,
    say: Callable[[str], None] = print,
) -> StepResult:
    """Evaluate (or serve) every cell of the study whose run is completed: each evaluated
    arm's policy on each ground, with the single override ``contact=<ground>`` (on its
    own ground that is its home evaluation). Cells of runs not completed are reported as
    failures."""
    result = StepResult()
    by_key = {(p.arm, p.seed): p for p in planned}
    registry = RunRegistry(engine)
    composed: dict[str, object] = {}
    for arm, seed, ground in evaluation_cells(study):
        if seed not in arm_seeds(study, arm) or (arm, seed) not in by_key:
            continue
        result.items += 1
        item = by_key[(arm, seed)]
        run = registry.find(item.config_hash)
        if run is None or run.status != "completed":
            state = "absent" if run is None else run.status
            result.failures.append(f"{arm} seed {seed} on {ground}: its run is {state}")
            say(f"{arm}, seed {seed} on {ground}: skipped, run {state}")
            continue
        if ground not in composed:
            # The ground's preset and this process's runtime (threads, progress bars).
            composed[ground] = compose(
                [f"scale={study.scale}", *study.run_overrides, f"contact={ground}"],
                validate_config=False,
            )
        cfg = composed[ground]
        try:
            ev = evaluate_stored_policy(
                engine,
                run.id,
                [f"contact={ground}"],
                composed=cfg,
                progress=bool(cfg.runtime.progress),
            )
        except Exception as exc:  # one failed evaluation must not stop the others
            result.failures.append(f"{arm} seed {seed} on {ground}: {_first_line(exc)}")
            say(f"{arm}, seed {seed} on {ground}: failed ({result.failures[-1]})")
            continue
        say(f"{arm}, seed {seed} on {ground}: evaluation {ev.id} {ev.status}")
    return result
