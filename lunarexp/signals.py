"""Ways a run is told to stop: SIGTERM as an exception in the main thread (like Ctrl-C's
KeyboardInterrupt), and :class:`StopTraining` from a per-iteration callback.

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

_DATABASE_PACKAGES = ("sqlalchemy", "psycopg")
_REDELIVER_S = 0.05
"""Delay before a signal deferred out of a database call is sent again (database calls of a
run take milliseconds; SLURM allows KillWait, 30 s by default, before SIGKILL)."""
_MEANING = {signal.SIGUSR2: " (SLURM's warning before the job's time limit, or a preemption)"}
"""What a signal says about why the run is stopped, where its name alone does not."""


class RunInterrupted(Exception):
    """The run was asked to stop (SIGTERM or Ctrl-C)."""


class StopTraining(Exception):
    """Raised by a trainer's ``on_iteration`` callback to end training early (e.g. an
    Optuna prune). The iteration's row is already written; no checkpoint is saved for the
    stop, and the pipeline marks the run failed with the message as its error."""


@contextlib.contextmanager
def sigterm_raises():
    """Context in which SIGTERM (and SIGUSR2 in a SLURM job) raises :class:`RunInterrupted`
    (main thread only; elsewhere it changes nothing)."""
    job = os.environ.get("SLURM_JOB_ID")
    where = f" in SLURM job {slurm_job_label()}" if job else ""

    def handler(signum, frame):
        if _in_database_call(frame):
            timer = threading.Timer(_REDELIVER_S, os.kill, (os.getpid(), signum))
            timer.daemon = True
            timer.start()
            return
        raise RunInterrupted(f"received signal {signal.Signals(signum).name}{where}"
                             f"{_MEANING.get(signum, '')}")

    signums = [signal.SIGTERM, signal.SIGUSR2] if job else [signal.SIGTERM]
    try:
        previous = {s: signal.signal(s, handler) for s in signums}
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
