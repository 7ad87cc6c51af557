"""Where lunarexp-tune reads and writes (issue 37, findings 4 and 5): it names its database
first, keeps its runs' artifacts and its exported preset beside a SQLite ``--db`` (or
under ``results_dir=``), never in the package's conf/, and creates no database by
mistake. No training: a study of zero trials, or one told by hand."""

from __future__ import annotations

import pytest

import lunarexp.config
from lunarexp.cli.tune import main as tune_main
from lunarexp.tune.settings import TuneSettings
from lunarexp.tune.space import load_space
from lunarexp.tune.study import create_or_load, run_overrides


def _exit_2(capsys, argv) -> str:
    with pytest.raises(SystemExit) as exc:
        tune_main(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err


def test_a_study_names_its_database_first_and_keeps_its_runs_beside_it(tmp_path, capsys):
    (tmp_path / "exp").mkdir()
    url = f"sqlite:///{tmp_path}/exp/study.db"
    tune_main(["--db", url, "--study", "s", "--trials", "0"])
    first = capsys.readouterr().err.splitlines()[0]
    assert first.startswith(
        f"lunarexp-tune: database {url}; new file; artifacts in {tmp_path}/exp/runs/study-"
    )
    cfg = lunarexp.config.compose(
        run_overrides(TuneSettings(db_url=url, study="s"), load_space("report"))
    )
    assert cfg.results_dir == str(tmp_path / "exp")


def test_results_dir_among_the_overrides_moves_the_runs(tmp_path):
    settings = TuneSettings(
        db_url=f"sqlite:///{tmp_path}/study.db",
        study="s",
        overrides=(f"results_dir={tmp_path}/elsewhere",),
    )
    cfg = lunarexp.config.compose(run_overrides(settings, load_space("report")))
    assert cfg.results_dir == str(tmp_path / "elsewhere")


def test_a_study_database_in_a_missing_folder_is_refused_unless_asked_for(tmp_path, capsys):
    url = f"sqlite:///{tmp_path}/typo/study.db"
    (line,) = _exit_2(capsys, ["--db", url, "--study", "s", "--trials", "0"]).strip().splitlines()
    assert "folder" in line and "typo does not exist" in line
    assert not (tmp_path / "typo").exists()
    tune_main(["--db", url, "--study", "s", "--trials", "0", "db.create_dirs=true"])
    assert (tmp_path / "typo" / "study.db").is_file()


def test_reading_a_study_of_a_missing_database_creates_none(tmp_path, capsys):
    missing = tmp_path / "study.db"
    for flag in ("--table", "--export"):
        err = _exit_2(capsys, ["--db", f"sqlite:///{missing}", "--study", "s", flag])
        assert "no database file" in err and not missing.exists()


def test_export_writes_the_preset_beside_the_database_not_into_conf(tmp_path, capsys):
    url = f"sqlite:///{tmp_path}/study.db"
    settings = TuneSettings(db_url=url, study="handmade", heartbeat_s=0)  # ask/tell
    study = create_or_load(settings)
    trial = study.ask()
    weights = load_space("report").sample(trial)
    study.tell(trial, 0.5)

    tune_main(["--db", url, "--study", "handmade", "--export"])

    preset = tmp_path / "presets" / "reward" / "tuned_handmade.yaml"
    assert f"--config-dir {tmp_path / 'presets'} reward=tuned_handmade" in capsys.readouterr().out
    assert not (lunarexp.config.CONF_DIR / "reward" / "tuned_handmade.yaml").exists()
    assert f"lunarexp --config-dir {tmp_path / 'presets'}" in preset.read_text()
    cfg = lunarexp.config.compose(
        [f"hydra.searchpath=[file://{tmp_path / 'presets'}]", "reward=tuned_handmade"]
    )
    assert cfg.reward.name == "tuned_handmade"
    assert {t: cfg.reward.weights[t] for t in weights} == pytest.approx(weights)
