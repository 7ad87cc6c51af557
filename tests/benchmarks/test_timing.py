"""benchmarks/timing.py: variants interleaved round by round, medians and IQRs; and the
env benchmark runs and reports its ratios with their spread."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.insert(0, str(BENCH))
from timing import interleaved, median_iqr  # noqa: E402


def test_cases_run_interleaved_and_the_warmup_round_is_dropped():
    calls = []
    t = interleaved(
        {"a": lambda: calls.append("a") or 1.0, "b": lambda: calls.append("b") or 2.0},
        rounds=3,
        warmup_rounds=1,
    )
    assert calls == ["a", "b"] * 4
    np.testing.assert_array_equal(t["a"], [1.0, 1.0, 1.0])
    np.testing.assert_array_equal(t["b"], [2.0, 2.0, 2.0])


def test_median_and_interquartile_range_by_hand():
    # 1..9: median 5, quartiles 3 and 7 (linear interpolation) -> IQR 4.
    assert median_iqr(range(1, 10)) == (5.0, 4.0)


def test_a_case_returning_something_else_than_seconds_is_refused():
    with pytest.raises(TypeError, match="case 'x' returned tuple"):
        interleaved({"x": lambda: (1, 2)}, rounds=1)


@pytest.mark.slow
def test_env_benchmark_prints_medians_with_their_iqr():
    proc = subprocess.run(
        [
            sys.executable,
            str(BENCH / "env_step.py"),
            "--num-envs",
            "4",
            "--rounds",
            "2",
            "--steps",
            "2",
            "--soft-steps",
            "1",
            "--settle-steps",
            "2",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    for key in ("bare_substeps_per_s", "rigid_overhead", "soft_substep_over_rigid", "rft_share"):
        assert out[key] > 0 and out[f"{key}_iqr"] >= 0, key
