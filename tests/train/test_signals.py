"""SIGINT and SIGTERM alike as RunInterrupted, named by stage, and never inside a database
call."""

from __future__ import annotations

import os
import signal
import time

import pytest
from sqlalchemy import create_engine, event, text

from lunarexp.signals import RunInterrupted, during, stop_signals_raise

STOP_SIGNALS = [signal.SIGINT, signal.SIGTERM]


def _engine_whose_function_signals(tmp_path, signum):
    """SQLite engine with a SQL function ``kill_me()`` that sends this process ``signum``
    while the statement runs (as ``scancel`` or Ctrl-C may, during a run's database write)."""
    engine = create_engine(f"sqlite:///{tmp_path / 'db.sqlite'}")

    def kill_me():
        os.kill(os.getpid(), signum)
        time.sleep(0.01)  # the handler has run by now, inside the statement
        return 1

    @event.listens_for(engine, "connect")
    def _register(dbapi_conn, _record):
        dbapi_conn.create_function("kill_me", 0, kill_me)

    return engine


@pytest.mark.parametrize("signum", STOP_SIGNALS, ids=lambda s: s.name)
def test_sigint_and_sigterm_raise_run_interrupted_naming_the_signal(signum):
    before = signal.getsignal(signum)
    with pytest.raises(RunInterrupted) as info, stop_signals_raise():
        os.kill(os.getpid(), signum)
        time.sleep(5)
    assert str(info.value) == f"interrupted by {signum.name}"
    assert signal.getsignal(signum) is before


def test_an_interrupt_passes_through_handlers_of_exception():
    # As Ctrl-C's KeyboardInterrupt does: code that records or wraps any Exception (numba's
    # compiler, a failure handler) must not turn a SIGTERM into an error.
    with pytest.raises(RunInterrupted), stop_signals_raise():
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
        except Exception:
            pytest.fail("an interrupt was caught as an Exception")


def test_the_message_names_each_stage_innermost_first_and_how_far_it_got():
    with (
        pytest.raises(RunInterrupted) as info,
        stop_signals_raise(),
        during("training of run 3"),
        during("the RFT kernel compile"),
    ):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
    info.value.progress = "after 9 iterations; checkpoint saved"
    assert str(info.value) == (
        "interrupted by SIGTERM during the RFT kernel compile in "
        "training of run 3 after 9 iterations; checkpoint saved"
    )


def test_ctrl_c_s_own_keyboard_interrupt_is_a_sigint_interrupt_of_its_stage():
    # Where no handler of ours is installed, Python's raises a bare KeyboardInterrupt.
    with pytest.raises(RunInterrupted) as info, during("evaluation of run 1"):
        raise KeyboardInterrupt
    assert str(info.value) == "interrupted by SIGINT during evaluation of run 1"


def test_an_ignored_sigint_stays_ignored():
    # A shell starts a background job with SIGINT ignored: Ctrl-C is for the foreground.
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    sigterm = signal.getsignal(signal.SIGTERM)
    try:
        with stop_signals_raise():
            assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) is not sigterm
    finally:
        signal.signal(signal.SIGINT, previous)


def test_sigusr2_in_a_slurm_job_names_the_job_and_the_time_limit_warning(monkeypatch):
    monkeypatch.setenv("SLURM_JOB_ID", "42")
    monkeypatch.delenv("SLURM_ARRAY_JOB_ID", raising=False)
    # Should stop_signals_raise not take SIGUSR2, its default action would end pytest.
    previous = signal.signal(signal.SIGUSR2, lambda *_: None)
    try:
        with pytest.raises(RunInterrupted) as info, stop_signals_raise():
            os.kill(os.getpid(), signal.SIGUSR2)
            time.sleep(5)
    finally:
        signal.signal(signal.SIGUSR2, previous)
    assert str(info.value) == (
        "interrupted by SIGUSR2 in SLURM job 42 (SLURM's warning "
        "before the job's time limit, or a preemption)"
    )


@pytest.mark.parametrize("signum", STOP_SIGNALS, ids=lambda s: s.name)
def test_a_signal_during_a_database_statement_is_raised_after_it(tmp_path, signum):
    engine = _engine_whose_function_signals(tmp_path, signum)
    with engine.connect() as conn:
        with pytest.raises(RunInterrupted, match=signum.name), stop_signals_raise():
            # The statement completes (raising inside it would break the connection)...
            assert conn.execute(text("select kill_me()")).scalar() == 1
            done = time.monotonic()
            time.sleep(5)  # ...and the signal arrives once the call has returned.
        assert time.monotonic() - done < 1
        assert conn.execute(text("select 2")).scalar() == 2
    engine.dispose()
