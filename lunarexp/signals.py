"""Ways a run is told to stop: a signal as :class:`RunInterrupted` in the main thread, and
:class:`StopTraining` from a per-iteration callback.

SIGINT (Ctrl-C) and SIGTERM stop a run alike: inside :func:`stop_signals_raise` each raises
RunInterrupted wherever the main thread is (compiling the RFT kernel, training, evaluating,
writing rows), and whoever owns the run or evaluation marks it interrupted, so that the
same command resumes it. :func:`during` names what the process was doing in an interrupt
that passes through it, so that its message reads ``interrupted by SIGINT during the RFT
kernel compile in training of run 3``.

Inside a SLURM job, SIGUSR2 stops the run the same way: submitit asks SLURM to send it
``signal_delay_s`` before the job's time limit (``--signal=USR2@<delay>``; on sites with
``PreemptParameters=send_user_signal`` also on preemption), and its own handler would end
the job without a checkpoint. slurmctld checks time limits every 30 s and sends the
warning at the first check within ``signal_delay_s`` + 30 s of the limit, so it comes 0-30 s
earlier than asked (at once in a job shorter than that). ``scancel``, and a time limit
reached by a job still running, send SIGTERM.

A signal that arrives while the main thread is inside the database layer (SQLAlchemy or
psycopg) is not raised there: psycopg would be left with its command in progress, the
rollback that follows would fail, and the run would be recorded failed instead of
interrupted. The signal is sent again a moment later, until it finds the thread outside.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Iterator

_DATABASE_PACKAGES = ("sqlalchemy", "psycopg")
_REDELIVER_S = 0.05
"""Delay before a signal deferred out of a database call is sent again (database calls of a
run take milliseconds; SLURM allows KillWait, 30 s by default, before SIGKILL)."""
_MEANING = {signal.SIGUSR2: " (SLURM's warning before the job's time limit, or a preemption)"}
"""What a signal says about why the run is stopped, where its name alone does not."""


class RunInterrupted(KeyboardInterrupt):
    """The run was asked to stop by the signal ``signal_name`` (SIGINT: Ctrl-C; SIGTERM;
    SIGUSR2 in a SLURM job); ``detail`` says more (`` in SLURM job 42``).

    A KeyboardInterrupt, as Ctrl-C's own is: code that catches Exception to record or wrap
    an error (numba's compiler, a run's failure handler) lets it through, and code that
    cleans up after Ctrl-C (Optuna marks the trial failed) does the same for SIGTERM."""

    def __init__(self, signal_name: str = "SIGINT", detail: str = ""):
        super().__init__(signal_name, detail)
        self.signal_name = signal_name
        self.detail = detail
        self.stages: list[str] = []
        """What the process was doing, innermost first (:func:`during`)."""
        self.progress = ""
        """How far the interrupted work got, e.g. ``after 9 iterations; checkpoint saved``."""

    def __str__(self) -> str:
        where = f" during {' in '.join(self.stages)}" if self.stages else ""
        done = f" {self.progress}" if self.progress else ""
        return f"interrupted by {self.signal_name}{self.detail}{where}{done}"


class StopTraining(Exception):
    """Raised by a trainer's ``on_iteration`` callback to end training early (e.g. an
    Optuna prune). The iteration's row is already written; no checkpoint is saved for the
    stop, and the pipeline marks the run failed with the message as its error."""


def as_interrupted(exc: KeyboardInterrupt) -> RunInterrupted:
    """``exc`` as a RunInterrupted: itself, or for the KeyboardInterrupt of Python's own
    Ctrl-C handler (raised outside :func:`stop_signals_raise`) one of SIGINT."""
    return exc if isinstance(exc, RunInterrupted) else RunInterrupted("SIGINT")


@contextlib.contextmanager
def during(what: str) -> Iterator[None]:
    """Context whose interrupts name ``what`` (``training of run 3``) as a stage of theirs."""
    try:
        yield
    except RunInterrupted as exc:
        exc.stages.append(what)
        raise
    except KeyboardInterrupt as exc:
        stop = as_interrupted(exc)
        stop.stages.append(what)
        raise stop from exc


@contextlib.contextmanager
def stop_signals_raise() -> Iterator[None]:
    """Context in which SIGINT, SIGTERM (and SIGUSR2 in a SLURM job) raise
    :class:`RunInterrupted` (main thread only; elsewhere it changes nothing). A signal this
    process ignores when the context is entered (SIGINT in a shell's background job) stays
    ignored."""
    job = os.environ.get("SLURM_JOB_ID")
    where = f" in SLURM job {slurm_job_label()}" if job else ""

    def handler(signum, frame):
        if _in_database_call(frame):
            timer = threading.Timer(_REDELIVER_S, os.kill, (os.getpid(), signum))
            timer.daemon = True
            timer.start()
            return
        raise RunInterrupted(signal.Signals(signum).name, f"{where}{_MEANING.get(signum, '')}")

    signums = [signal.SIGINT, signal.SIGTERM] + ([signal.SIGUSR2] if job else [])
    try:
        previous = {
            s: signal.signal(s, handler)
            for s in signums
            if signal.getsignal(s) is not signal.SIG_IGN
        }
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)


def slurm_job_label() -> str | None:
    """This process's SLURM job as ``squeue`` names it (``123`` or array task ``123_4``),
    or None outside SLURM."""
    array = os.environ.get("SLURM_ARRAY_JOB_ID")
    if array and os.environ.get("SLURM_ARRAY_TASK_ID"):
        return f"{array}_{os.environ['SLURM_ARRAY_TASK_ID']}"
    return os.environ.get("SLURM_JOB_ID")


def _in_database_call(frame) -> bool:
    """Whether ``frame`` or a caller of it runs code of the database layer."""
    while frame is not None:
        if frame.f_globals.get("__name__", "").split(".")[0] in _DATABASE_PACKAGES:
            return True
        frame = frame.f_back
    return False
