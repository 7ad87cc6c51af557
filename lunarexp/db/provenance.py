"""What produced a run: the git commit of lunarexp, the versions of key packages and the
CPU it ran on."""

from __future__ import annotations

import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path

TRACKED_PACKAGES = (
    "torch",
    "mujoco",
    "rsl-rl-lib",
    "numpy",
    "numba",
    "hydra-core",
    "omegaconf",
    "optuna",
    "sqlalchemy",
    "pandas",
    "trimesh",
)

_PACKAGE_DIR = Path(__file__).resolve().parents[1]


def code_version() -> tuple[str | None, bool | None]:
    """``(commit, dirty)`` of the git checkout holding the lunarexp package.

    ``dirty`` is True when tracked files differ from the commit (untracked files are
    ignored). ``(None, None)`` when the package is not in a git checkout or git is absent.
    """
    try:
        commit = _git("rev-parse", "HEAD")
        status = _git("status", "--porcelain", "--untracked-files=no")
    except (OSError, subprocess.CalledProcessError, subprocess.TimeoutExpired):
        return None, None
    return commit, bool(status)


def code_version_label(commit: str | None, dirty: bool | None) -> str | None:
    """``"<commit>"`` or ``"<commit>-dirty"``; None without a commit."""
    if commit is None:
        return None
    return commit + ("-dirty" if dirty else "")


def package_versions(names: tuple[str, ...] = TRACKED_PACKAGES) -> dict[str, str | None]:
    """Installed version of each distribution in ``names`` (None when not installed)."""
    versions: dict[str, str | None] = {}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def machine() -> dict[str, str | int | None]:
    """The CPU this process runs on: ``cpu`` (model name), ``cpus`` (logical cores),
    ``torch_cpu_capability`` (the vector instruction set torch's kernels dispatch to, e.g.
    ``AVX512``) and ``platform``. Float kernels may round differently on another CPU, so a
    seed reproduces a training bit for bit on one machine, not necessarily on another."""
    import torch  # here: provenance is read where a run starts, after torch is loaded anyway

    return {
        "cpu": _cpu_model(),
        "cpus": os.cpu_count(),
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "platform": platform.platform(),
    }


def _cpu_model() -> str | None:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name":
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or None


def _git(*args: str) -> str:
    result = subprocess.run(
        ["git", "-C", str(_PACKAGE_DIR), *args],
        capture_output=True,
        text=True,
        check=True,
        timeout=10,
    )
    return result.stdout.strip()
