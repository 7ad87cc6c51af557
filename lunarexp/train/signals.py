"""Ways a run is told to stop: SIGTERM as an exception in the main thread (like Ctrl-C's
KeyboardInterrupt), and :class:`StopTraining` from a per-iteration callback."""

from __future__ import annotations

import contextlib
import signal


class RunInterrupted(Exception):
    """The run was asked to stop (SIGTERM or Ctrl-C)."""


class StopTraining(Exception):
    """Raised by a trainer's ``on_iteration`` callback to end training early (e.g. an
    Optuna prune). The iteration's row is already written; no checkpoint is saved for the
    stop, and the pipeline marks the run failed with the message as its error."""


@contextlib.contextmanager
def sigterm_raises():
    """Context in which SIGTERM raises :class:`RunInterrupted` (main thread only; elsewhere it
    changes nothing)."""
    def handler(signum, frame):
        raise RunInterrupted(f"received signal {signal.Signals(signum).name}")

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
