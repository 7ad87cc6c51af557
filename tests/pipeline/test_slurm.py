"""Sweeps on a real (one-node) SLURM cluster with PostgreSQL: every job under sbatch, soft
jobs queued behind their twins, one slot enough, scheduler kills recorded and resumed, and
one Optuna study shared by two jobs.

Needs the cluster of ``.ci/slurm.sh`` (``eval "$(bash .ci/slurm.sh)"``) and PostgreSQL;
skips with the script's reason where its daemons could not start. Sized for CI: the runs
are a few PPO iterations of 4 environments, one sweep serves the first two tests, and each
kill the test sends is sent once the run's row shows a checkpoint, never after a wall-clock
delay. One job's time limit expires for real (about a minute, SLURM's own clock).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text
from sqlalchemy.exc import ProgrammingError

from lunarexp.train.checkpoints import checkpoint_path

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]
TINY = [
    "scale.num_envs=4",
    "scale.iterations=2",
    "scale.eval_traversals=1",
    "scale.eval_duration_scale=0.02",
    "ppo.num_steps_per_env=4",
    "runtime.progress=false",
]

pytestmark = [pytest.mark.slow, pytest.mark.postgres]


@pytest.fixture(scope="module")
def slurm() -> dict[str, str]:
    """The partition and CPU count of the test cluster; skips saying why it is absent."""
    if os.environ.get("LUNAREXP_TEST_SLURM_PARTITION"):
        return {
            "partition": os.environ["LUNAREXP_TEST_SLURM_PARTITION"],
            "cpus": os.environ.get("LUNAREXP_TEST_SLURM_CPUS", "1"),
        }
    reason = os.environ.get("LUNAREXP_TEST_SLURM_UNAVAILABLE")
    pytest.skip(
        f"SLURM could not start: {reason}"
        if reason
        else 'no SLURM test cluster; run: eval "$(bash .ci/slurm.sh)"'
    )


def _sweep(
    slurm,
    pg_url,
    results: Path,
    *overrides: str,
    cpus: int = 1,
    timeout_min: int = 10,
    check: bool = True,
    background: bool = False,
):
    args = [
        str(BIN / "lunarexp"),
        "--config-dir",
        str(REPO / "sweeps"),
        "--config-name",
        "slurm",
        "-m",
        f"hydra.launcher.partition={slurm['partition']}",
        f"hydra.launcher.cpus_per_task={cpus}",
        "hydra.launcher.mem_gb=null",
        f"hydra.launcher.timeout_min={timeout_min}",
        f"db.url={pg_url}",
        f"results_dir={results}",
        *TINY,
        *overrides,
    ]
    results.mkdir(parents=True, exist_ok=True)
    if background:
        return subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=results.parent
        )
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600, cwd=results.parent)
    if check:
        assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-4000:]
    return proc


def _q(url: str, sql: str, **params):
    eng = create_engine(url)
    try:
        with eng.connect() as conn:
            return conn.execute(text(sql), params).fetchall()
    finally:
        eng.dispose()


def _job_logs(results: Path, sweep: int = -1) -> dict[str, str]:
    """Each SLURM job's stdout in the ``sweep``-th launch into ``results`` (submitit names
    the folder by job id)."""
    launch = sorted((results / "hydra" / "multirun").glob("*"))[sweep]
    return {p.parent.name: p.read_text() for p in launch.glob(".submitit/*/*_0_log.out")}


def _submission(results: Path, job: str) -> str:
    """The sbatch script submitit wrote for ``job`` (an array task shares its array's)."""
    base = job.split("_")[0]
    scripts = list((results / "hydra" / "multirun").glob(f"*/.submitit/{base}*/*_submission.sh"))
    assert scripts, f"no submission script for job {job}"
    return scripts[0].read_text()


def _sacct(job_ids) -> dict[str, tuple[str, datetime, datetime, int]]:
    """State, start, end and CPUs of each job; waits (up to 60 s) until accounting has every
    end."""
    for _ in range(120):
        out = subprocess.run(
            [
                "sacct",
                "-n",
                "-P",
                "-X",
                "-o",
                "JobID,State,Start,End,AllocCPUS",
                *[f"-j{j}" for j in job_ids],
            ],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        rows = [line.split("|") for line in out.splitlines()]
        if rows and all(r[3] != "Unknown" for r in rows):
            return {
                job: (state, datetime.fromisoformat(start), datetime.fromisoformat(end), int(cpus))
                for job, state, start, end, cpus in rows
            }
        time.sleep(0.5)
    raise AssertionError(f"sacct has no end for some of {job_ids}:\n{out}")


@dataclass
class Sweep:
    url: str
    results: Path
    runs: list  # (id, contact, seed, status, parent_run_id) per runs row
    logs: dict[str, str]  # job id -> its stdout
    jobs: dict  # job id -> sacct's (state, start, end, CPUs)
    job_of: dict[int, str]  # run id -> the job that trained it


@pytest.fixture(scope="module")
def one_slot_sweep(slurm, pg_module_url, tmp_path_factory) -> Sweep:
    """``contact=soft,rigid seed=0,1`` with every job asking for all of the node's CPUs, so
    that SLURM runs one job at a time. The soft jobs come first in the sweep's order: had
    they not been queued behind their twins, the first of them would start first and train
    its twin itself (or hold the only slot waiting for it)."""
    results = tmp_path_factory.mktemp("one_slot") / "results"
    _sweep(slurm, pg_module_url, results, "contact=soft,rigid", "seed=0,1", cpus=int(slurm["cpus"]))
    runs = _q(pg_module_url, "select id, contact, seed, status, parent_run_id from runs")
    logs = _job_logs(results)
    job_of = {
        r[0]: job
        for job, out in logs.items()
        for r in runs
        if f"starting run {r[0]} ({r[1]}" in out
    }
    return Sweep(
        pg_module_url, results, runs, logs, _sacct({j.split("_")[0] for j in logs}), job_of
    )


def test_a_sweep_runs_every_job_under_sbatch_and_no_soft_job_waits_for_its_twin(one_slot_sweep):
    s = one_slot_sweep
    assert sorted((r[1], r[2], r[3]) for r in s.runs) == [
        ("rigid", 0, "completed"),
        ("rigid", 1, "completed"),
        ("soft", 0, "completed"),
        ("soft", 1, "completed"),
    ]
    rigid = {r[2]: r[0] for r in s.runs if r[1] == "rigid"}
    assert all(r[4] == rigid[r[2]] for r in s.runs if r[1] == "soft")
    counts = dict(_q(s.url, "select run_id, count(*) from train_iterations group by run_id"))
    # the twins train 2 iterations; each soft run counts on from the transfer to the same 2
    assert all(counts[r[0]] == 2 for r in s.runs if r[1] == "rigid")
    assert all(counts[r[0]] >= 1 for r in s.runs if r[1] == "soft")

    assert len(s.logs) == 4, "one SLURM job per run"
    text_all = "\n".join(s.logs.values())
    for run_id in rigid.values():  # each twin trained once, by its own job
        assert text_all.count(f"starting run {run_id} (rigid") == 1
    assert "waiting for run" not in text_all, "a soft job held a node while its twin trained"
    assert {s.jobs[j][0] for j in s.logs} == {"COMPLETED"}, "every job ran under sbatch"
    for r in s.runs:
        if r[1] == "soft":
            twin_job, own_job = s.job_of[r[4]], s.job_of[r[0]]
            # Queued behind the job that trains its twin, and started once that one ended.
            assert f"#SBATCH --dependency=afterany:{twin_job}\n" in _submission(s.results, own_job)
            assert s.jobs[own_job][1] >= s.jobs[twin_job][2]


def test_one_node_slot_finishes_a_rigid_and_soft_sweep(slurm, one_slot_sweep):
    s = one_slot_sweep
    assert {r[3] for r in s.runs} == {"completed"} and len(s.runs) == 4
    # Each job held every CPU of the node, so the four ran one after another.
    spans = sorted((start, end) for _, start, end, _ in s.jobs.values())
    assert {cpus for *_, cpus in s.jobs.values()} == {int(slurm["cpus"])}
    assert all(later[0] >= earlier[1] for earlier, later in zip(spans, spans[1:], strict=False))


ITERATIONS = 80
"""Of the killed runs: a checkpoint every 2 iterations, the kill sent once the first is
recorded. The ~76 left take >= 4 s even at 0.05 s per iteration (this size costs ~0.1 s of
CPU per iteration on the CI machine's cores), several times the ~0.5 s from the row's
update to the signal reaching the run, so no run ends before its kill."""


def _array_jobs(proc) -> dict[int, str]:
    """The sweep's SLURM array tasks by index (its order: seed 0, seed 1), once queued."""
    for _ in range(1200):
        assert proc.poll() is None, proc.stdout.read()
        out = subprocess.run(
            ["squeue", "-h", "-r", "-o", "%i"], capture_output=True, text=True, check=True
        ).stdout.split()
        tasks = {int(j.split("_")[1]): j for j in out if "_" in j}
        if len(tasks) == 2:
            return tasks
        time.sleep(0.25)
    raise AssertionError("the sweep's two jobs were not submitted")


def _signal_at_first_checkpoint(pg_url, proc, signals: dict[int, list[str]]) -> dict[int, int]:
    """Send each seed's ``scancel`` arguments as soon as its run's row records a checkpoint
    (a bounded poll); the iteration of that checkpoint per seed."""
    jobs = _array_jobs(proc)
    seen: dict[int, int] = {}
    for _ in range(2400):
        assert proc.poll() is None, proc.stdout.read()
        try:
            rows = _q(
                pg_url,
                "select seed, last_checkpoint_iteration from runs "
                "where last_checkpoint_iteration is not null",
            )
        except ProgrammingError:  # the jobs have not created the tables yet
            rows = []
        for seed, it in rows:
            if seed not in seen:
                subprocess.run(["scancel", *signals[seed], jobs[seed]], check=True)
                seen[seed] = it
        if len(seen) == len(signals):
            return seen
        time.sleep(0.25)
    raise AssertionError(f"no checkpoint recorded in time (seen: {seen})")


def _when_stopped(pg_url, timeout_s: float = 120) -> dict[int, tuple]:
    """Each seed's (status, error, last checkpoint) once no run is running any more."""
    t0 = time.time()
    while time.time() - t0 < timeout_s:
        rows = {
            r[0]: r[1:]
            for r in _q(pg_url, "select seed, status, error, last_checkpoint_iteration from runs")
        }
        if all(r[0] != "running" for r in rows.values()):
            return rows
        time.sleep(0.25)
    raise AssertionError(f"runs still running after their signals: {rows}")


def test_scancel_and_the_time_limit_signal_are_recorded_and_the_relaunch_resumes(
    slurm, pg_url, tmp_path
):
    """Seed 0's job is cancelled (``scancel``: SIGTERM), seed 1's gets SIGUSR2, each once
    its run has a checkpoint; both are recorded interrupted with the signal and the job, and
    the same sweep launched again resumes each from its checkpoint to the end.

    SIGUSR2 stands for the time limit: submitit submits every job with
    ``--signal=USR2@<signal_delay_s>``, so a job nearing its limit first hears of it as
    SLURM sending SIGUSR2 to its steps; ``scancel --signal=USR2`` sends the same signal to
    the same processes, at a point the test chooses (the script's flag is asserted below).
    A real expiry, which lands at an iteration no test chooses, is the next test's.
    """
    results = tmp_path / "results"
    sweep = ["seed=0,1", f"scale.iterations={ITERATIONS}", "ppo.save_interval=2"]
    proc = _sweep(slurm, pg_url, results, *sweep, background=True)
    jobs = _array_jobs(proc)
    assert re.search(r"^#SBATCH --signal=USR2@\d+$", _submission(results, jobs[1]), re.M)
    first = _signal_at_first_checkpoint(pg_url, proc, {0: [], 1: ["--signal=USR2"]})
    rows = _when_stopped(pg_url)
    warning = " (SLURM's warning before the job's time limit, or a preemption)"
    for seed, signal, meaning in ((0, "SIGTERM", ""), (1, "SIGUSR2", warning)):
        status, error, it = rows[seed]
        assert status == "interrupted", (seed, rows[seed])
        # The checkpoint the interrupt saved holds every iteration done, and training was
        # stopped well before its end.
        assert first[seed] <= it < ITERATIONS
        said = re.escape(f"interrupted by {signal} in SLURM job {jobs[seed]}{meaning}")
        assert re.fullmatch(
            rf"{said} during training of run \d+ after {it} iterations; "
            "checkpoint saved",
            error,
        ), error
    before = dict(
        _q(
            pg_url,
            "select r.seed, array_agg(t.iteration_time_s order by "
            "t.iteration) from runs r join train_iterations t "
            "on t.run_id = r.id where t.iteration <= r.last_checkpoint_iteration "
            "group by r.seed",
        )
    )

    # Relaunched at once: the first launcher notices its jobs' ends only at its next
    # (sparse) sacct poll, and is checked afterwards.
    _sweep(slurm, pg_url, results, *sweep)
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode != 0, "the launcher reports the jobs that did not finish"
    assert _sacct([jobs[0]])[jobs[0]][0].startswith("CANCELLED")
    assert sorted(_q(pg_url, "select seed, status from runs")) == [
        (0, "completed"),
        (1, "completed"),
    ]
    for seed, its, times in _q(
        pg_url,
        "select r.seed, array_agg(t.iteration order by "
        "t.iteration), array_agg(t.iteration_time_s order by "
        "t.iteration) from runs r join train_iterations t "
        "on t.run_id = r.id group by r.seed",
    ):
        it = rows[seed][2]
        assert its == list(range(1, ITERATIONS + 1))
        # The relaunch kept iterations 1..it as trained before the kill (a run restarted
        # from scratch would rewrite them all) and said it resumed (below). Not checked:
        # that iteration it + 1's time differs from all of those: time.time() differences
        # are multiples of its float spacing (2.4e-7 s today), and a coincidence among ~400
        # values failed once.
        assert times[:it] == before[seed]
    resumed = "\n".join(_job_logs(results).values())
    assert resumed.count("resuming run") == 2


SIGNAL_DELAY_S = 10
"""The time-limit test's ``signal_delay_s``. slurmctld checks limits every 30 s and sends
the warning at the first check within ``signal_delay_s`` + 30 s of the limit: submitit's
default (120 s) would have it sent at the job's first check, before the run has started.
With 10 s, a 1-minute job hears SIGUSR2 20-50 s after its start (the check's phase is
slurmctld's), and SIGTERM from the limit would come 60-90 s after it."""

LIMIT_ITERATIONS = 1000
"""Of the run whose time limit expires: 45 s of training or more wherever an iteration takes
0.045 s or longer (0.10 s measured on the 2-core machine beside other jobs, PostgreSQL writes
included), so it still trains when the latest warning comes, 50 s after the job's start
less the ~7 s the run takes to begin."""


def _only_job(results: Path, proc) -> str:
    """The id of the sweep's one SLURM job (submitit submits a sweep of one as a plain job,
    not an array), once submitted."""
    for _ in range(1200):
        assert proc.poll() is None, proc.stdout.read()
        jobs = [
            d.name
            for d in (results / "hydra" / "multirun").glob("*/.submitit/*")
            if d.name.isdigit()
        ]
        if jobs:
            (job,) = jobs
            return job
        time.sleep(0.25)
    raise AssertionError("the sweep's job was not submitted")


def _when_run_stops(pg_url, timeout_s: float = 150) -> tuple[float, tuple]:
    """(time.time() when seen, (status, error, last checkpoint, artifact dir)) of the only
    run once it has started and is no longer running."""
    t0 = time.time()
    while time.time() - t0 < timeout_s:
        try:
            rows = _q(
                pg_url, "select status, error, last_checkpoint_iteration, artifact_dir from runs"
            )
        except ProgrammingError:  # the job has not created the tables yet
            rows = []
        if rows and rows[0][0] != "running":
            return time.time(), tuple(rows[0])
        time.sleep(0.25)
    raise AssertionError(f"the run did not stop within {timeout_s} s: {rows}")


def test_a_time_limit_that_expires_is_recorded_and_the_relaunch_resumes(slurm, pg_url, tmp_path):
    """A job submitted with a 1-minute limit and ``signal_delay_s`` = 10 s trains past it:
    SLURM's own warning (SIGUSR2, ``--signal=USR2@10``) reaches the run between SLURM's
    earliest and the limit, the run saves a checkpoint, is recorded interrupted with that
    reason and ends before SLURM would kill it; the same sweep launched again with a longer
    limit resumes it from that checkpoint to the end."""
    results = tmp_path / "results"
    sweep = [
        "seed=0",
        f"scale.iterations={LIMIT_ITERATIONS}",
        "ppo.save_interval=2",
        f"hydra.launcher.signal_delay_s={SIGNAL_DELAY_S}",
    ]
    proc = _sweep(slurm, pg_url, results, *sweep, timeout_min=1, background=True)
    job = _only_job(results, proc)
    script = _submission(results, job)
    assert "#SBATCH --time=1\n" in script
    assert f"#SBATCH --signal=USR2@{SIGNAL_DELAY_S}\n" in script
    stopped_at, (status, error, it, artifact_dir) = _when_run_stops(pg_url)
    state, start, end, _ = _sacct([job])[job]
    limit = start.timestamp() + 60

    assert status == "interrupted", (
        f"{status}, {error}: a run that completes before the "
        "warning trains too fast for LIMIT_ITERATIONS"
    )
    said = re.escape(
        f"interrupted by SIGUSR2 in SLURM job {job} (SLURM's warning before "
        "the job's time limit, or a preemption)"
    )
    assert re.fullmatch(
        rf"{said} during training of run \d+ after {it} iterations; "
        "checkpoint saved",
        error,
    ), error
    assert 0 < it < LIMIT_ITERATIONS, "stopped by the warning, not by running out of work"
    assert checkpoint_path(artifact_dir, it).is_file()
    # Warned no earlier than signal_delay_s + 30 s before the limit (sacct's start is
    # whole seconds, rounded down), and the job ended before it: SLURM never had to send
    # SIGTERM.
    assert limit - SIGNAL_DELAY_S - 30 <= stopped_at < limit + 1, stopped_at - limit
    assert state != "TIMEOUT" and end.timestamp() < limit, (state, end - start)
    before = [
        t for (t,) in _q(pg_url, "select iteration_time_s from train_iterations order by iteration")
    ][:it]

    # Relaunched at once, with the 10-minute limit (the first launcher notices its job's
    # end only at its next sacct poll, and is checked afterwards).
    _sweep(slurm, pg_url, results, *sweep)
    proc.communicate(timeout=300)
    assert proc.returncode != 0, "the launcher reports the job that did not finish"
    assert _q(pg_url, "select status, error from runs") == [("completed", None)]
    its, times = zip(
        *_q(pg_url, "select iteration, iteration_time_s from train_iterations order by iteration"),
        strict=True,
    )
    assert list(its) == list(range(1, LIMIT_ITERATIONS + 1))
    # Iterations 1..it are the ones trained before the limit (a restart from scratch would
    # have rewritten them all), and the job log says it resumed.
    assert list(times[:it]) == before
    (log,) = _job_logs(results).values()
    assert "resuming run 1 (rigid, seed 0" in log


def test_two_slurm_jobs_share_one_optuna_study_on_postgresql(slurm, pg_url, tmp_path):
    tune = [
        str(BIN / "lunarexp-tune"),
        "--db",
        pg_url,
        "--study",
        "slurm",
        "--trials",
        "1",
        "--n-startup-trials",
        "0",
        "--pruner",
        "none",
        *TINY,
        f"results_dir={tmp_path / 'results'}",
    ]
    cmd = " ".join(f"'{a}'" for a in tune)
    ids = [
        subprocess.run(
            [
                "sbatch",
                "--parsable",
                f"--partition={slurm['partition']}",
                "--cpus-per-task=1",
                f"--output={tmp_path}/tune_%j.out",
                f"--wrap={cmd}",
            ],
            capture_output=True,
            text=True,
            check=True,
            cwd=tmp_path,
        ).stdout.strip()
        for _ in range(2)
    ]
    t0 = time.time()
    while subprocess.run(
        ["squeue", "-h", "-j", ",".join(ids)], capture_output=True, text=True
    ).stdout.strip():
        assert time.time() - t0 < 600, "tune jobs still queued or running"
        time.sleep(1)
    logs = "\n".join(p.read_text() for p in tmp_path.glob("tune_*.out"))
    assert {s for s, *_ in _sacct(ids).values()} == {"COMPLETED"}, logs
    trials = _q(
        pg_url,
        "select t.number, t.state from trials t join studies s "
        "on s.study_id = t.study_id where s.study_name = 'slurm'",
    )
    assert sorted(trials) == [(0, "COMPLETE"), (1, "COMPLETE")], logs
    runs = _q(pg_url, "select trial_number, contact, pid from runs where study_name = 'slurm'")
    assert sorted((r[0], r[1]) for r in runs) == [
        (0, "rigid"),
        (0, "soft"),
        (1, "rigid"),
        (1, "soft"),
    ]
    assert len({r[2] for r in runs}) == 2, "each trial ran in its own job"
