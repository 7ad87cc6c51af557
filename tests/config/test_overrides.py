"""Misspelt keys, groups and presets on the command line: one line naming the nearest valid
names, before Hydra composes anything (lunarexp.config.overrides)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from lunarexp.config import CONF_DIR, ConfigError
from lunarexp.config.overrides import check_overrides, override_args


@pytest.mark.parametrize(
    "override, message",
    [
        ("contact.zta=1", "contact.zta: contact has no key 'zta' (did you mean contact.zeta"),
        ("contct=soft", "contct: the config has no key 'contct' (did you mean contact?)"),
        (
            "contact=sfot",
            "contact=sfot: no preset 'sfot' in group contact (choices: rft3d, rigid, "
            "soft, soft_agarwal, soft_report) (did you mean soft?)",
        ),
        ("contact=rigid,sfot", "contact=sfot: no preset 'sfot'"),
        ("+contact.zta=1", "+ adds keys only inside open mappings such as reward.weights"),
        ("tune=quick", "tune: the config has no key 'tune'"),
        (
            "reward.weights.lin_vel_zz=-1",
            "reward.weights has no key 'lin_vel_zz' in the chosen presets",
        ),
        (
            "reward.params.lin_vel_progress.overshoot_slope=3",
            "reward.params has no key 'lin_vel_progress'",
        ),
    ],
)
def test_a_misspelt_override_is_one_line_naming_the_nearest_names(override, message):
    with pytest.raises(ConfigError) as info:
        check_overrides([override], CONF_DIR)
    assert message in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "overrides",
    [
        ["contact=soft", "seed=3"],
        ["contact=rigid,soft", "seed=0,1,2"],
        ["reward=quick", "reward.weights.swing_foot_depth=-2"],
        ["reward=quick", "reward.params.lin_vel_progress.overshoot_slope=3"],
        ["+reward.weights.swing_foot_depth=-1"],
        ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "~force"],
        ["scale=glob(*)"],
        ["contact.zeta=-1"],  # a value: validation's to refuse, not this check's
    ],
)
def test_valid_overrides_pass(overrides):
    check_overrides(overrides, CONF_DIR)


def test_only_key_value_arguments_are_overrides_and_another_primary_config_is_not_checked():
    assert override_args(["-m", "contact=soft", "--cfg", "job", "seed=1"]) == [
        "contact=soft",
        "seed=1",
    ]
    assert override_args(["--config-dir", "sweeps", "--config-name", "slurm", "x=1"]) is None
    assert override_args(["--config-name=slurm", "x=1"]) is None


def test_the_cli_refuses_a_misspelt_group_with_one_line_and_exit_2(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "lunarexp.cli.main", "contact=sfot", f"results_dir={tmp_path}"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines == [
        "lunarexp: contact=sfot: no preset 'sfot' in group contact (choices: "
        "rft3d, rigid, soft, soft_agarwal, soft_report) (did you mean soft?)"
    ]
    assert not (tmp_path / "runs").exists()


def test_a_bad_value_is_refused_before_torch_or_mujoco_is_imported(tmp_path):
    # Stand-ins for the heavy packages that fail on import: the refusal must come first.
    for name in ("torch", "mujoco", "numba"):
        (tmp_path / "fake" / name).mkdir(parents=True)
        (tmp_path / "fake" / name / "__init__.py").write_text(
            f"raise ImportError('{name} imported before validation')\n"
        )
    env = {**os.environ, "PYTHONPATH": str(tmp_path / "fake")}
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "lunarexp.cli.main",
            "seed=-1",
            f"results_dir={tmp_path}/r",
            f"db.url=sqlite:///{tmp_path}/r/x.db",
            "db.create_dirs=true",
        ],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines()[-1] == (
        "lunarexp: invalid lunarexp config: seed = -1: must be an integer >= 0"
    )
