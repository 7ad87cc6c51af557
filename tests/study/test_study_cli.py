"""``lunarexp-study`` end to end at smoke scale: from an empty database it trains every arm,
evaluates the matrix and writes the effects; run again it trains and evaluates nothing new
and redoes only an evaluation left unfinished."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from sqlalchemy import create_engine, text

from lunarexp.study.definition import load_study
from lunarexp.study.effects import KEY_COLUMNS, METRICS, contrasts

pytestmark = pytest.mark.slow

STUDY = str(Path(sys.executable).parent / "lunarexp-study")
# Four arms (R_plus, and soil at both zetas, all from R) keep it near a minute on 2 cores;
# rft3d and the variants are composed in tests/study/test_study_definition.py.
OVERRIDES = [
    "scale=smoke",
    "seeds=[0,1]",
    "variant_seeds=[0,1]",
    "traversals=1",
    "only_arms=[R,R_plus,S,S_report]",
]
TINY = [
    "scale.num_envs=4",
    "scale.eval_duration_scale=0.02",
    "ppo.num_steps_per_env=4",
    "runtime.progress=false",
]
COLUMNS = [
    "metric",
    "speed",
    "effect",
    "ground",
    "estimate",
    "ci_low",
    "ci_high",
    "n_seeds",
    "report_sign",
    "agrees",
]


def _study(tmp_path: Path, step: str, *extra: str) -> subprocess.CompletedProcess:
    args = [
        STUDY,
        step,
        "--db",
        f"sqlite:///{tmp_path}/study.db",
        "--out",
        str(tmp_path / "out"),
        *OVERRIDES,
        *extra,
    ]
    for override in TINY:
        args += ["--run-override", override]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=400)
    assert proc.returncode == 0, f"{step} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def _q(tmp_path: Path, sql: str):
    engine = create_engine(f"sqlite:///{tmp_path}/study.db")
    with engine.begin() as conn:
        result = conn.execute(text(sql))
        rows = result.fetchall() if result.returns_rows else None
    engine.dispose()
    return rows


def _counts(tmp_path: Path) -> tuple:
    return _q(
        tmp_path,
        "SELECT (SELECT COUNT(*) FROM runs), (SELECT COUNT(*) FROM "
        "train_iterations), (SELECT COUNT(*) FROM evaluations), "
        "(SELECT COUNT(*) FROM rollouts)",
    )[0]


def test_the_study_runs_from_an_empty_database_and_resumes_without_repeating(tmp_path):
    _study(tmp_path, "run", "--html")

    runs = _q(tmp_path, "SELECT id, contact, seed, parent_run_id, config FROM runs ORDER BY id")
    assert len(runs) == 8  # 4 arms x 2 seeds; R is every other arm's twin
    rigid = {}
    for rid, contact, seed, _, config in runs:
        if contact == "rigid" and not json.loads(config)["curriculum"]["soil_phase_on_rigid"]:
            rigid[seed] = rid
    for rid, contact, seed, parent, _ in runs:
        if rid not in rigid.values():
            assert parent == rigid[seed], (rid, contact)  # R_plus, S, S_report start from R
    # the matrix: 4 arms x 2 seeds x 3 grounds, each on its home ground a home evaluation
    evaluations = _q(tmp_path, "SELECT status, home FROM evaluations")
    assert len(evaluations) == 24 and {s for s, _ in evaluations} == {"completed"}
    assert sum(bool(h) for _, h in evaluations) == 8

    out = tmp_path / "out"
    effects = pd.read_csv(out / "effects.csv", keep_default_na=False, na_values=[""])
    by_seed = pd.read_csv(out / "effects_by_seed.csv")
    assert set(COLUMNS) <= set(effects.columns)
    assert set(KEY_COLUMNS) | {"seed", "value"} <= set(by_seed.columns)
    study = load_study(overrides=OVERRIDES)
    expected = {
        (m, s, c.effect, c.arm, c.ground)
        for c in contrasts(study)
        for s in ("slow", "fast")
        for m in METRICS
    }
    assert len(expected) == 22 * 2 * len(METRICS)
    assert set(effects[KEY_COLUMNS].itertuples(index=False, name=None)) == expected
    assert len(effects) == len(expected)

    grouped = by_seed.groupby(KEY_COLUMNS)["value"]
    keyed = effects.set_index(KEY_COLUMNS)
    means = grouped.mean()
    assert keyed.loc[means.index, "estimate"].to_numpy() == pytest.approx(means.to_numpy())
    assert (keyed.loc[means.index, "n_seeds"].to_numpy() == grouped.size().to_numpy()).all()
    # one interval by hand: two seeds, mean +- t_{0.975, 1} sd / sqrt(2), t_{0.975, 1} =
    # tan(0.475 pi) = 12.7062 (df = 1 is the Cauchy law)
    key = ("mcot", "slow", "ground", "S", "soft")
    d = by_seed.set_index(KEY_COLUMNS).loc[key, "value"].to_numpy()
    half = math.tan(0.475 * math.pi) * d.std(ddof=1) / math.sqrt(2)
    row = keyed.loc[key]
    assert (row["ci_low"], row["ci_high"]) == pytest.approx((d.mean() - half, d.mean() + half))
    spans = effects[(effects["ci_low"] <= 0) & (effects["ci_high"] >= 0)]
    assert len(spans) and (spans["agrees"] == "unresolved").all()
    assert set(effects["agrees"]) <= {"yes", "no", "unresolved", "no claim"}
    assert "Effects" in (out / "study.html").read_text()

    # Killed mid-evaluation: the evaluation stays 'running' under a dead owner.
    ((cross,),) = _q(tmp_path, "SELECT MIN(id) FROM evaluations WHERE NOT home")
    _q(tmp_path, f"UPDATE evaluations SET status = 'running', pid = 999999999 WHERE id = {cross}")
    before = _counts(tmp_path)
    again = _study(tmp_path, "run")
    assert "cached" in again.stdout
    assert f"redoing evaluation {cross}" in again.stdout
    assert again.stdout.count("starting") == 0  # no run and no other evaluation
    assert _counts(tmp_path) == before
    assert _q(tmp_path, f"SELECT status FROM evaluations WHERE id = {cross}") == [("completed",)]

    status = _study(tmp_path, "status")
    assert "8/8 runs and 24/24 evaluations completed" in status.stdout
