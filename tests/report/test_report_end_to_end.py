"""End to end: the real ``lunarexp`` smoke sweep into a temporary record, then
``lunarexp-report`` on it, both as processes."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest


def _script(name: str) -> str:
    found = Path(sys.executable).with_name(name)
    return str(found) if found.exists() else shutil.which(name) or name


@pytest.mark.slow
def test_smoke_sweep_then_report(tmp_path):
    url = f"sqlite:///{tmp_path / 'smoke.db'}"
    sweep = subprocess.run(
        [
            _script("lunarexp"),
            "-m",
            "contact=rigid,soft",
            "seed=0",
            "runtime.progress=false",
            f"db.url={url}",
            f"results_dir={tmp_path / 'results'}",
        ],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert sweep.returncode == 0, sweep.stderr[-3000:]
    out = tmp_path / "report"
    report = subprocess.run(
        [_script("lunarexp-report"), "--db", url, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert report.returncode == 0, report.stderr[-3000:]
    assert "Absolute joint torque (Nm, per joint)" in report.stdout
    assert "rigid - soft [95 % CI]" in report.stdout and "n/a (1 seed)" in report.stdout
    for name in ("traversal_slow", "traversal_fast", "gait", "seeds", "outliers"):
        assert (out / f"{name}.md").is_file()
    # One paired traversal (rigid next to soft) per scenario, slow and fast.
    assert len(list(out.glob("torque_*.png"))) == 2
