"""The installed packages are the locked ones when the environment was set up from
requirements.lock (scripts/setup.sh writes the mode to <venv>/lunarexp-setup)."""

from __future__ import annotations

import importlib.metadata
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
LOCK = ROOT / "requirements.lock"


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def locked_versions(text: str) -> dict[str, str]:
    """{canonical name: version} of a pip-freeze style lock (comments and blanks skipped)."""
    pins = {}
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        name, sep, version = line.partition("==")
        if not sep:
            raise ValueError(f"requirements.lock: not an exact pin: {line!r}")
        pins[_canonical(name)] = version.strip()
    return pins


def test_lock_pins_every_line_exactly_and_includes_the_cpu_torch():
    pins = locked_versions(LOCK.read_text())
    assert pins["torch"].endswith("+cpu"), "the lock must keep torch's CPU build"
    for name in ("mujoco", "rsl-rl-lib", "hydra-core", "optuna", "sqlalchemy", "pandas"):
        assert name in pins, name


def test_installed_versions_are_the_locked_ones():
    mode_file = Path(sys.prefix) / "lunarexp-setup"
    mode = mode_file.read_text().strip() if mode_file.exists() else None
    if mode != "lock":
        pytest.skip(
            f"environment not set up from the lock ({mode_file}: {mode!r}); "
            "`bash scripts/setup.sh` installs it"
        )
    installed = {
        _canonical(d.metadata["Name"]): d.version for d in importlib.metadata.distributions()
    }
    differ = {
        name: (version, installed.get(name, "not installed"))
        for name, version in locked_versions(LOCK.read_text()).items()
        if installed.get(name) != version
    }
    assert not differ, (
        "installed versions differ from requirements.lock (locked, installed): "
        + ", ".join(f"{n} {v}" for n, v in sorted(differ.items()))
    )
