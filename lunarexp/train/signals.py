"""SIGTERM as an exception in the main thread, like Ctrl-C's KeyboardInterrupt."""

from __future__ import annotations

import contextlib
import signal


class RunInterrupted(Exception):
    """The run was asked to stop (SIGTERM or Ctrl-C)."""


@contextlib.contextmanager
def sigterm_raises():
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
