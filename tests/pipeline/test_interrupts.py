"""SIGINT (Ctrl-C) and SIGTERM alike at each stage of ``lunarexp`` and ``lunarexp-eval``, as
real processes: the RFT kernel compile, the home evaluation, a stored policy's evaluation.
Each is recorded interrupted (never failed), the process prints one line naming the signal
and the stage and exits with 130 without a traceback, and the same command run again
finishes the work.

Each signal is sent once the child has announced the stage (a line it prints inside it),
not after a fixed sleep; the stage then lasts seconds (the compile ~10 s, an evaluation of
32 traversals per scenario ~2 s), against the milliseconds the signal takes to arrive.
(SIGTERM and SIGINT while training: tests/pipeline/test_runs.py.)"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from sqlalchemy import create_engine, text

LUNAREXP = str(Path(sys.executable).parent / "lunarexp")
LUNAREXP_EVAL = str(Path(sys.executable).parent / "lunarexp-eval")
TINY = [
    "scale.num_envs=4",
    "scale.eval_traversals=1",
    "scale.eval_duration_scale=0.02",
    "ppo.num_steps_per_env=4",
    "runtime.progress=false",
    "scale.iterations=1",
]
LONG_EVALUATION = "scale.eval_traversals=32"
"""Untrained policies fall within a second of simulated time, so an evaluation lasts by
its traversals (32 per scenario: ~2 s on 2 cores)."""
STOP_SIGNALS = [
    pytest.param(signal.SIGINT, id="SIGINT"),
    pytest.param(signal.SIGTERM, id="SIGTERM"),
]

pytestmark = pytest.mark.slow


class _Child:
    """A CLI process whose stdout and stderr are read line by line on threads, so that a
    test can wait for a line and the child never blocks on a full pipe."""

    def __init__(self, args: list[str]):
        self.proc = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        self.lines: dict[str, list[str]] = {"stdout": [], "stderr": []}
        self._changed = threading.Condition()
        self._readers = [
            threading.Thread(target=self._read, args=(name,), daemon=True) for name in self.lines
        ]
        for reader in self._readers:
            reader.start()

    def _read(self, name: str) -> None:
        for line in getattr(self.proc, name):
            with self._changed:
                self.lines[name].append(line.rstrip("\n"))
                self._changed.notify_all()
        with self._changed:
            self._changed.notify_all()

    def wait_for(self, pattern: str, timeout_s: float = 300) -> re.Match:
        """The first line of stdout or stderr that matches ``pattern``, once printed."""
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while True:
                for line in self.lines["stdout"] + self.lines["stderr"]:
                    if found := re.search(pattern, line):
                        return found
                alive = any(reader.is_alive() for reader in self._readers)
                assert alive and time.monotonic() < deadline, (
                    f"no line matching {pattern!r}:\n{self.output()}"
                )
                self._changed.wait(timeout=1.0)

    def stop(self, signum: signal.Signals, timeout_s: float = 120) -> int:
        """Send ``signum``; the exit status once the child has ended."""
        self.proc.send_signal(signum)
        code = self.proc.wait(timeout=timeout_s)
        for reader in self._readers:
            reader.join(timeout=timeout_s)
        return code

    def output(self) -> str:
        return "\n".join(self.lines["stdout"] + ["--- stderr ---"] + self.lines["stderr"])


@pytest.fixture
def start():
    """``start(args)`` launches a :class:`_Child`; any still running at the end is killed."""
    children: list[_Child] = []

    def launch(args: list[str]) -> _Child:
        children.append(_Child(args))
        return children[-1]

    yield launch
    for child in children:
        if child.proc.poll() is None:
            child.proc.kill()
            child.proc.wait()


def _lunarexp(tmp_path: Path, *overrides: str) -> list[str]:
    return [
        LUNAREXP,
        f"db.url=sqlite:///{tmp_path}/runs.db",
        f"results_dir={tmp_path}/results",
        *TINY,
        *overrides,
    ]


def _q(url: str, sql: str, **params) -> list[tuple]:
    engine = create_engine(url)
    with engine.connect() as conn:
        rows = conn.execute(text(sql), params).fetchall()
    engine.dispose()
    return rows


def _rerun(args: list[str]) -> str:
    proc = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f"{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _assert_one_clean_line(child: _Child, code: int, line: str) -> None:
    """Exit 130, no traceback, and ``line`` last on stderr."""
    assert code == 130, child.output()
    assert "Traceback" not in "\n".join(child.lines["stderr"]), child.output()
    assert child.lines["stderr"][-1] == line, child.output()


def test_sigint_during_the_rft_kernel_compile_interrupts_the_run_and_a_rerun_resumes_it(
    tmp_path, start
):
    # Transfer at iteration 0: the soft run trains without a rigid twin, so the compile is
    # the first thing it does.
    args = _lunarexp(tmp_path, "contact=soft", "scale.transfer_iteration=0")
    child = start(args)
    child.wait_for(r"compiling the RFT kernel")
    code = child.stop(signal.SIGINT)

    stage = "the RFT kernel compile in training of run 1"
    _assert_one_clean_line(
        child,
        code,
        f"lunarexp: interrupted by SIGINT during {stage}; rerun the same command to resume",
    )
    url = f"sqlite:///{tmp_path}/runs.db"
    assert _q(url, "select status, error from runs") == [
        ("interrupted", f"interrupted by SIGINT during {stage}")
    ]

    assert "resuming run 1" in _rerun(args)
    assert _q(url, "select status, error from runs") == [("completed", None)]


@pytest.mark.parametrize("signum", STOP_SIGNALS)
def test_a_signal_during_the_home_evaluation_interrupts_run_and_evaluation_and_a_rerun_redoes_it(
    tmp_path, start, signum
):
    args = _lunarexp(tmp_path, LONG_EVALUATION)
    child = start(args)
    child.wait_for(r"run 1: evaluating \(home evaluation 1\)")
    code = child.stop(signum)

    name = signum.name
    _assert_one_clean_line(
        child,
        code,
        f"lunarexp: interrupted by {name} during evaluation "
        "of run 1; rerun the same command to resume",
    )
    url = f"sqlite:///{tmp_path}/runs.db"
    assert _q(url, "select status, error, last_checkpoint_iteration from runs") == [
        ("interrupted", f"interrupted by {name} during evaluation of run 1", 1)
    ]
    assert _q(url, "select status, error from evaluations") == [
        ("interrupted", f"interrupted by {name}")
    ]
    assert _q(url, "select count(*) from rollouts") == [(0,)], "no partial evaluation kept"

    assert "resuming run 1" in _rerun(args)
    assert _q(url, "select status from runs") == [("completed",)]
    assert _q(url, "select status, error from evaluations") == [("completed", None)]
    # 32 traversals of each of the two scenarios (slow, fast)
    assert _q(url, "select count(*) from rollouts where evaluation_id = 1") == [(64,)]


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> tuple[Path, str]:
    """(folder, database URL) with run 1, a rigid policy trained for one iteration."""
    folder = tmp_path_factory.mktemp("interrupt_eval")
    _rerun(_lunarexp(folder))
    return folder, f"sqlite:///{folder}/runs.db"


@pytest.mark.parametrize("signum", STOP_SIGNALS)
def test_a_signal_during_lunarexp_eval_interrupts_the_evaluation_and_a_rerun_redoes_it(
    trained, start, signum
):
    folder, url = trained
    friction = {signal.SIGINT: "0.6", signal.SIGTERM: "0.5"}[signum]  # an evaluation each
    args = [
        LUNAREXP_EVAL,
        "--db",
        url,
        "--run",
        "1",
        f"eval.friction={friction}",
        LONG_EVALUATION,
        f"results_dir={folder}/results",
        "runtime.progress=false",
    ]
    child = start(args)
    eid = int(child.wait_for(r"starting evaluation (\d+):").group(1))
    code = child.stop(signum)

    said = f"interrupted by {signum.name} during evaluation {eid} of run 1's policy"
    _assert_one_clean_line(
        child, code, f"lunarexp-eval: {said}; rerun the same command to evaluate again"
    )
    assert _q(url, "select status, error from evaluations where id = :e", e=eid) == [
        ("interrupted", said)
    ]
    assert _q(url, "select count(*) from rollouts where evaluation_id = :e", e=eid) == [(0,)]
    assert _q(url, "select status from runs") == [("completed",)], "the run is not touched"

    assert f"redoing evaluation {eid}" in _rerun(args)
    assert _q(url, "select status, error from evaluations where id = :e", e=eid) == [
        ("completed", None)
    ]
    assert _q(url, "select count(*) from rollouts where evaluation_id = :e", e=eid) == [(64,)]
