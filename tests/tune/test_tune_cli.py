"""lunarexp-tune refuses bad input before any training (exit status 2, one clear line)."""

from __future__ import annotations

import pytest

from lunarexp.cli.tune import main
from lunarexp.db import open_db


def _fails(capsys, argv) -> str:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err


def test_unknown_term_in_the_space_is_refused(capsys, tmp_path, db_url):
    space = tmp_path / "bad.yaml"
    space.write_text("terms:\n  foot_slip: {sign: -1, low: 0.1, high: 1.0}\n")
    err = _fails(capsys, ["--db", db_url, "--study", "s", "--trials", "1", "--space", str(space)])
    assert "terms.foot_slip: unknown reward term" in err


def test_weights_set_by_override_are_refused(capsys, db_url):
    err = _fails(
        capsys, ["--db", db_url, "--study", "s", "--trials", "1", "reward.weights.action_rate=-1"]
    )
    assert "the tuner sets the reward preset" in err


def test_a_study_name_that_cannot_name_a_preset_is_refused(capsys, db_url):
    err = _fails(capsys, ["--db", db_url, "--study", "a/b", "--trials", "1"])
    assert "study name 'a/b'" in err


def test_export_of_a_missing_study_is_refused(capsys, db_url):
    open_db(db_url).dispose()  # a database without that study
    err = _fails(capsys, ["--db", db_url, "--study", "nothing", "--export"])
    assert "no study 'nothing'" in err


def test_resuming_a_study_with_another_setup_is_refused(capsys, db_url):
    main(["--db", db_url, "--study", "s", "--trials", "0"])  # creates it, trains nothing
    assert "study s: 0 trials" in capsys.readouterr().out
    err = _fails(capsys, ["--db", db_url, "--study", "s", "--trials", "1", "seed=1"])
    assert "study 's' exists with another config_hash" in err
