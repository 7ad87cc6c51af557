"""``--enqueue-base``: the study's first trial is the composed config's own weights."""

from __future__ import annotations

from dataclasses import replace

import optuna
import pandas as pd
import pytest
from optuna.trial import TrialState

from lunarexp.cli.tune import main as tune_main
from lunarexp.db import open_db
from lunarexp.tune.settings import TuneError, TuneSettings
from lunarexp.tune.space import load_space
from lunarexp.tune.storage import open_storage
from lunarexp.tune.study import BASE_TRIAL_ATTR, base_params, create_or_load, enqueue_base
from lunarexp.tune.table import trials_table

from .conftest import tiny_overrides


def _settings(db_url, root, *extra) -> TuneSettings:
    return TuneSettings(
        db_url=db_url,
        study="base",
        space="quick",
        overrides=(*tiny_overrides(root), "scale=quick", *extra),
    )


def test_the_base_trial_holds_quicks_weights_and_is_queued_once(db_url, tmp_path):
    settings = _settings(db_url, tmp_path)
    space = load_space("quick")
    study = create_or_load(settings)
    assert enqueue_base(study, settings, space)
    assert not enqueue_base(study, settings, space)  # a resumed study does not queue it again
    trials = optuna.load_study(study_name="base", storage=open_storage(db_url, None)).trials
    assert [t.state for t in trials] == [TrialState.WAITING]
    # conf/reward/quick.yaml's weights, as magnitudes of the Optuna params.
    assert trials[0].system_attrs["fixed_params"] == {
        "reward.gait_phase": 1.0,
        "reward.swing_foot_depth": 10.0,
        "reward.lin_vel_progress": 0.5,
        "reward.lin_vel_z": 1.0,
        "reward.undesired_contact": 1.0,
        "reward.action_rate": 0.08,
    }
    assert trials[0].user_attrs[BASE_TRIAL_ATTR] is True


def test_a_base_weight_the_space_cannot_sample_is_refused_by_name(db_url, tmp_path):
    space_file = tmp_path / "narrow.yaml"  # quick's gait_phase weight is 1.0: outside
    space_file.write_text("base: quick\nterms:\n  gait_phase: {sign: 1, low: 2.0, high: 3.0}\n")
    settings = TuneSettings(
        db_url=db_url, study="base", space=str(space_file), overrides=tiny_overrides(tmp_path)
    )
    with pytest.raises(TuneError, match=r"gait_phase is 1.0, outside .* \[2.0, 3.0\]"):
        base_params(settings, load_space(str(space_file)))


def test_the_trials_table_shows_the_queued_base_trial(db_url, tmp_path, capsys):
    settings = _settings(db_url, tmp_path)
    study = create_or_load(settings)
    enqueue_base(study, settings, load_space("quick"))
    table = trials_table(study)
    assert list(table.trial) == [0] and list(table.state) == ["WAITING"]
    assert bool(table.base[0]) and table["w.swing_foot_depth"][0] == -10.0
    assert table.objective.isna().all() and table.score_soft.isna().all()

    csv = tmp_path / "trials.csv"
    tune_main(["--db", db_url, "--study", "base", "--table", "--csv", str(csv)])
    out = capsys.readouterr().out
    assert "WAITING" in out and "w.gait_phase" in out
    assert pd.read_csv(csv)["w.action_rate"].tolist() == [-0.08]


def test_the_table_of_a_missing_study_is_refused(db_url, capsys):
    open_db(db_url).dispose()  # a database without that study
    with pytest.raises(SystemExit) as exc:
        tune_main(["--db", db_url, "--study", "nobody", "--table"])
    assert exc.value.code == 2 and "no study 'nobody'" in capsys.readouterr().err


def test_another_studys_completed_trials_are_queued_once_to_be_rescored(db_url, tmp_path):
    from optuna.distributions import FloatDistribution

    from lunarexp.tune.study import RESCORED_ATTR, enqueue_trials_of

    source = create_or_load(replace(_settings(db_url, tmp_path), study="first"))
    dist = {"reward.gait_phase": FloatDistribution(0.3, 3.0, log=True)}
    source.add_trial(
        optuna.trial.create_trial(params={"reward.gait_phase": 0.5}, distributions=dist, value=0.9)
    )
    source.add_trial(
        optuna.trial.create_trial(
            state=TrialState.FAIL, params={"reward.gait_phase": 2.0}, distributions=dist
        )
    )
    # Study "base": the same runs, scored by another objective.
    settings = replace(_settings(db_url, tmp_path), objective="evaluation")
    study = create_or_load(settings)
    assert enqueue_trials_of(study, settings, "first") == 1  # the completed one only
    assert enqueue_trials_of(study, settings, "first") == 0
    (queued,) = study.get_trials(deepcopy=False)
    assert queued.system_attrs["fixed_params"] == {"reward.gait_phase": 0.5}
    assert queued.user_attrs[RESCORED_ATTR] == "first#0"


def test_trials_of_a_study_with_other_runs_are_refused(db_url, tmp_path):
    from lunarexp.tune.study import enqueue_trials_of

    create_or_load(replace(_settings(db_url, tmp_path), study="first"))
    settings = _settings(db_url, tmp_path, "seed=1")
    with pytest.raises(TuneError, match="another config_hash"):
        enqueue_trials_of(create_or_load(settings), settings, "first")
