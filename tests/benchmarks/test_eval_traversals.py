"""benchmarks/eval_traversals.py: evaluation against training collection per
env-substep, rigid and soft, with the soft extrapolation to the report's evaluation."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.mark.slow
def test_eval_benchmark_prints_both_rates_their_ratio_and_the_extrapolation():
    proc = subprocess.run(
        [sys.executable, str(BENCH / "eval_traversals.py"), "--quick"],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    for contact in ("rigid", "soft"):
        for key in (
            f"{contact}_eval_us_per_env_substep",
            f"{contact}_collect_us_per_env_substep",
            f"{contact}_eval_over_collect",
        ):
            assert out[key] > 0 and out[f"{key}_iqr"] >= 0, key
        shares = [
            out[f"{contact}_eval_{phase}_share"] for phase in ("setup", "simulate", "rows", "store")
        ]
        assert all(0 <= s <= 1 for s in shares) and sum(shares) <= 1.001, contact
    # 100 traversals x (2500 + 1250 control steps) x 16 substeps at 800 Hz physics.
    assert "6,000,000 env-substeps" in proc.stdout
    assert out["soft_100_per_scenario_extrapolated_s"] > 0
