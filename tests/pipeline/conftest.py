"""Fixtures of the end-to-end tests."""

from __future__ import annotations

import signal

import pytest


@pytest.fixture(autouse=True)
def _sigint_reaches_the_children():
    """The CLI processes a test starts get Ctrl-C's SIGINT: a child inherits an ignored
    SIGINT (pytest started as a shell's background job), and lunarexp keeps an ignored
    signal ignored, while a caught one is reset to the default in the child."""
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        yield
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
