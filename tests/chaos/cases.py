"""Chaos cases: a smoke run killed at drawn moments, relaunched until it completes, the
database audited after every step (:mod:`invariants`).

One :func:`kill_chain` injects, in one run, a SIGKILL during training, one during a
checkpoint write, optionally a torn checkpoint file (the newest ``model_<k>.pt`` cut short,
as a power loss or a copy cut short leaves it), one during the home evaluation's writes,
then relaunches the run to completion; with ``eval_kill`` it then SIGKILLs a
``lunarexp-eval`` of the run's policy and relaunches that too. Every moment is drawn from
one seed, printed first (``chaos seed S: ...``) so that a failure replays with the same
seed; the kills are the processes' own (:mod:`inject`), so no moment depends on timing,
and every moment must pass. :func:`migration_kill` SIGKILLs a ``lunarexp`` inside the
migration of an older database's schema, and relaunches it.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from .invariants import Audit, audit, sqlite_url

REPO = Path(__file__).resolve().parents[2]
INJECT = Path(__file__).with_name("inject.py")
ITERATIONS = 6
SAVE_INTERVAL = 2
SMOKE = [
    "scale=smoke",
    "scale.num_envs=4",
    f"scale.iterations={ITERATIONS}",
    f"ppo.save_interval={SAVE_INTERVAL}",
    "ppo.num_steps_per_env=4",
    "scale.eval_traversals=2",
    "scale.eval_duration_scale=0.02",
    "runtime.progress=false",
]
"""A run of 6 iterations, checkpoints every 2 and at the transfer iteration, 2 traversals
of each scenario 1 s (slow) and 0.5 s (fast) long: a launch takes seconds."""
EVAL_OVERRIDE = "eval.friction=0.6"
TIMED_OUT = 124
"""The exit status :func:`launch` reports for a process it killed after LAUNCH_TIMEOUT_S."""
LAUNCH_TIMEOUT_S = 900
"""Generous: a launch takes seconds, but minutes on a machine whose cores are busy."""


class ChaosFailure(AssertionError):
    """A chaos case found a broken invariant; the message starts with the seed."""


@dataclass
class Launch:
    """One process of a case: what it was asked to do and how it ended."""

    label: str
    returncode: int
    stdout: str
    stderr: str

    @property
    def killed(self) -> bool:
        return self.returncode == -9

    def output(self) -> str:
        return f"{self.stdout}\n--- stderr ---\n{self.stderr}"


@dataclass
class ChainResult:
    """What one :func:`kill_chain` injected and found."""

    seed: int
    faults: Counter = field(default_factory=Counter)
    launches: list[Launch] = field(default_factory=list)
    audits: list[Audit] = field(default_factory=list)

    @property
    def final(self) -> Audit:
        return self.audits[-1]


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR",)}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    return env


def run_overrides(folder: Path, run_seed: int) -> list[str]:
    return [
        f"db.url={sqlite_url(folder)}",
        f"results_dir={folder}/results",
        *SMOKE,
        f"seed={run_seed}",
    ]


def launch(label: str, program: str, args: list[str], moment: str | None = None) -> Launch:
    """Run ``program`` (``lunarexp`` or ``lunarexp-eval``) with ``args``, killed at
    ``moment`` (:mod:`inject`) or left to finish."""
    if moment is None:
        module = {"lunarexp": "lunarexp.cli.main", "lunarexp-eval": "lunarexp.cli.eval"}[program]
        command = [sys.executable, "-m", module, *args]
    else:
        command = [sys.executable, str(INJECT), program, moment, *args]
    try:
        proc = subprocess.run(
            command, capture_output=True, text=True, timeout=LAUNCH_TIMEOUT_S, env=_env(), cwd=REPO
        )
    except subprocess.TimeoutExpired as exc:  # a launch that hangs fails the case too
        out, err = (
            b.decode() if isinstance(b, bytes) else b or "" for b in (exc.stdout, exc.stderr)
        )
        return Launch(f"{label} [{moment or 'no fault'}]", TIMED_OUT, out, err)
    return Launch(f"{label} [{moment or 'no fault'}]", proc.returncode, proc.stdout, proc.stderr)


def checkpoint_iterations(start: int, total: int = ITERATIONS) -> list[int]:
    """The iterations after ``start`` at which a training of :data:`SMOKE` saves a
    checkpoint: as :meth:`lunarexp.train.trainer.Trainer._should_save` decides, for its
    schedule (every ``ppo.save_interval``, the transfer iteration, the last)."""
    from lunarexp.config import compose
    from lunarexp.train.curriculum import schedule_from_config

    schedule = schedule_from_config(compose(SMOKE, validate_config=False))
    return [
        i
        for i in range(start + 1, total + 1)
        if i % SAVE_INTERVAL == 0 or i == schedule.transfer_iteration or i == total
    ]


def _newest_readable_checkpoint(run_dir: Path | None) -> int:
    """The iteration a resume of the run in ``run_dir`` starts from (0: none)."""
    from lunarexp.train.checkpoints import TornCheckpointError, readable_checkpoints

    if run_dir is None:
        return 0
    for k, _, state in readable_checkpoints(run_dir):
        if not isinstance(state, TornCheckpointError):
            return k
    return 0


def _run_folder(folder: Path, run_seed: int) -> Path | None:
    rows = _query(folder, "SELECT artifact_dir FROM runs WHERE seed = :s", s=run_seed)
    return Path(rows[0][0]) if rows else None


def copy_record(source: Path, target: Path) -> None:
    """Copy the database and the artifacts under ``source`` to ``target`` (the runs' rows
    pointing at the copied artifacts), for a test that damages a copy of one record."""
    import shutil
    import sqlite3

    shutil.copytree(source / "results", target / "results")
    old = sqlite3.connect(source / "runs.db")
    new = sqlite3.connect(target / "runs.db")
    try:
        old.backup(new)  # a consistent copy, the WAL's pages included
        new.execute(
            "UPDATE runs SET artifact_dir = replace(artifact_dir, ?, ?)",
            (str(source), str(target)),
        )
        new.commit()
    finally:
        old.close()
        new.close()


def _query(folder: Path, sql: str, **params) -> list[tuple]:
    from sqlalchemy import create_engine, text

    engine = create_engine(sqlite_url(folder))
    try:
        with engine.connect() as conn:
            return [tuple(r) for r in conn.execute(text(sql), params)]
    finally:
        engine.dispose()


class _Chain:
    def __init__(self, folder: Path, seed: int, run_seed: int, say) -> None:
        self.folder, self.seed, self.run_seed, self.say = folder, seed, run_seed, say
        self.rng = random.Random(seed)
        self.result = ChainResult(seed)
        self.torn: str | None = None

    def fail(self, message: str, launch: Launch | None = None) -> None:
        detail = f"\n{launch.label}:\n{launch.output()}" if launch is not None else ""
        raise ChaosFailure(f"chaos seed {self.seed} (it replays this): {message}{detail}")

    def step(self, kind: str | None, program: str, args: list[str], moment: str | None):
        self.say(
            f"chaos seed {self.seed}: {program} "
            + (f"SIGKILL at {moment}" if moment else "to the end")
        )
        done = launch(kind or "relaunch", program, args, moment)
        self.result.launches.append(done)
        if moment is not None:
            if not done.killed or "chaos: SIGKILL at" not in done.stderr:
                self.fail(f"{program} was to die at {moment}, exit {done.returncode}", done)
            self.result.faults[kind] += 1
        elif done.returncode != 0:
            self.fail(f"the relaunch of {program} exited {done.returncode}", done)
        found = audit(sqlite_url(self.folder), after_kill=moment is not None)
        self.result.audits.append(found)
        if not found.ok:
            self.fail(f"after {done.label}: " + "; ".join(found.problems), done)
        return done

    def tear_newest_checkpoint(self, fraction: float) -> None:
        """Cut the run's newest checkpoint file to its first ``fraction`` (what a power
        loss before the data reached the disk, or a copy cut short, leaves), if it has one."""
        run_dir = _run_folder(self.folder, self.run_seed)
        if run_dir is None:
            return
        from lunarexp.train.checkpoints import latest_checkpoint

        newest = latest_checkpoint(run_dir)
        if newest is None:
            return
        data = newest[1].read_bytes()
        newest[1].write_bytes(data[: int(len(data) * fraction)])
        self.say(f"chaos seed {self.seed}: tore {newest[1].name} at {fraction:.2f}")
        self.result.faults["torn checkpoint file"] += 1
        self.torn = newest[1].name


def kill_chain(
    folder: Path,
    seed: int,
    *,
    run_seed: int = 0,
    tear: bool | None = None,
    eval_kill: bool = False,
    say=print,
) -> ChainResult:
    """One chain of faults on the run ``seed=run_seed`` in the database under ``folder``
    (module docstring); raises :class:`ChaosFailure` at the first broken invariant.
    ``tear`` None draws whether a checkpoint file is torn."""
    c = _Chain(Path(folder), seed, run_seed, say)
    rng = c.rng
    args = run_overrides(c.folder, run_seed)

    trained = rng.randint(1, ITERATIONS)
    c.step(
        "train", "lunarexp", args, f"train:{trained}:{rng.choice(('before', 'inside', 'after'))}"
    )

    saves = checkpoint_iterations(_newest_readable_checkpoint(_run_folder(c.folder, run_seed)))
    phase = rng.choice(("before", "torn", "after"))
    moment = f"checkpoint:{rng.randint(1, len(saves))}:{phase}"
    if phase == "torn":
        moment += f":{rng.random():.3f}"
    c.step("checkpoint", "lunarexp", args, moment)

    drawn, fraction = rng.random() < 0.5, rng.random()  # drawn either way: one sequence
    if drawn if tear is None else tear:
        c.tear_newest_checkpoint(fraction)

    scenarios = 2  # slow and fast: each one batch of 2 traversals (STORE_ROWS_PER_TRANSACTION)
    phase = rng.choice(("before", "partial", "inside", "after"))
    killed = c.step("evaluate", "lunarexp", args, f"evaluate:{rng.randint(1, scenarios)}:{phase}")
    if c.torn is not None and f"skipping {c.torn}" not in killed.stdout:
        c.fail(f"the resume did not say it skipped the torn {c.torn}", killed)

    c.step(None, "lunarexp", args, None)

    if eval_kill:
        (run_id,) = _query(c.folder, "SELECT id FROM runs WHERE seed = :s", s=run_seed)[0]
        eval_args = [
            "--db",
            sqlite_url(c.folder),
            "--run",
            str(run_id),
            EVAL_OVERRIDE,
            f"results_dir={c.folder}/results",
            "runtime.progress=false",
        ]
        phase = rng.choice(("before", "partial", "inside", "after"))
        moment = f"evaluate:{rng.randint(1, scenarios)}:{phase}"
        c.step("lunarexp-eval", "lunarexp-eval", eval_args, moment)
        c.step(None, "lunarexp-eval", eval_args, None)
    return c.result


def downgrade_to_schema_6(folder: Path) -> None:
    """Make the database under ``folder`` one of schema version 6, as a lunarexp of that
    version left it: no views (the 7 -> 8 migration adds them) and ``runs`` without
    ``train_physics_hz`` (the 6 -> 7 migration adds and fills it)."""
    import sqlite3

    from lunarexp.db import SCHEMA_VERSION
    from lunarexp.db.views import VIEWS

    assert SCHEMA_VERSION == 8, "downgrade_to_schema_6 undoes the 6 -> 8 steps only: extend it"
    conn = sqlite3.connect(folder / "runs.db")
    try:
        for view in VIEWS:
            conn.execute(f"DROP VIEW {view}")
        conn.execute("ALTER TABLE runs DROP COLUMN train_physics_hz")
        conn.execute("UPDATE schema_info SET version = 6")
        conn.commit()
    finally:
        conn.close()


def schema_version(folder: Path) -> int:
    return _query(folder, "SELECT version FROM schema_info")[0][0]


def migration_kill(folder: Path, seed: int, *, run_seed: int = 0, say=print) -> ChainResult:
    """A database of schema 6 (runs recorded), a ``lunarexp`` SIGKILLed in its migration
    to 7 (before it, or with every statement run and no COMMIT): the database stays at 6;
    the relaunch migrates it and runs ``seed=run_seed``. Raises :class:`ChaosFailure`
    otherwise."""
    from lunarexp.db import SCHEMA_VERSION

    c = _Chain(Path(folder), seed, run_seed, say)
    downgrade_to_schema_6(c.folder)
    args = run_overrides(c.folder, run_seed)
    c.step("schema migration", "lunarexp", args, f"migrate:1:{c.rng.choice(('before', 'inside'))}")
    if schema_version(c.folder) != 6:
        c.fail(f"a migration killed before its COMMIT left schema {schema_version(c.folder)}")
    c.step(None, "lunarexp", args, None)
    if schema_version(c.folder) != SCHEMA_VERSION:
        c.fail(f"the relaunch left schema {schema_version(c.folder)}")
    physics = _query(c.folder, "SELECT count(*) FROM runs WHERE train_physics_hz IS NULL")
    if physics != [(0,)]:
        c.fail(f"runs left without train_physics_hz after the migration: {physics}")
    return c.result
