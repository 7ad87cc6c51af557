"""Starting the worker script of tests/db/db_workers.py as real processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

WORKERS = Path(__file__).with_name("db_workers.py")
REPO = Path(__file__).resolve().parents[2]


def start(command: str, *args: object) -> subprocess.Popen:
    """A running worker; its stdout yields JSON lines, its stdin keeps it alive."""
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.Popen(
        [sys.executable, str(WORKERS), command, *map(str, args)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def read_message(proc: subprocess.Popen) -> dict:
    """The next JSON line the worker printed; fails with its stderr if it died."""
    line = proc.stdout.readline()
    if not line:
        raise AssertionError(f"worker exited {proc.wait()}: {proc.stderr.read()}")
    return json.loads(line)
