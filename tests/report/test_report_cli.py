"""lunarexp-report: exit codes, formats, files and figures (in-process, on fixture records)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from matplotlib.image import imread

from lunarexp.cli.report import main
from lunarexp.db import open_db

TABLES = ("traversal_slow", "traversal_fast", "gait", "seeds", "outliers")


@pytest.mark.parametrize(
    ("fmt", "suffix", "marker"),
    [
        (
            "markdown",
            ".md",
            "| Absolute joint torque (Nm, per joint)",
        ),  # padded to the longest label
        ("latex", ".tex", r"\toprule"),
        ("csv", ".csv", "contact,scenario,metric,n,mean,sd,max"),
    ],
)
def test_each_format_writes_every_table(hand_db, tmp_path, capsys, fmt, suffix, marker):
    out = tmp_path / "out"
    assert main(["--db", hand_db[0], "--format", fmt, "--out", str(out), "--no-plots"]) == 0
    for name in TABLES:
        assert (out / f"{name}{suffix}").is_file()
    assert marker in (out / f"traversal_slow{suffix}").read_text()
    assert marker in capsys.readouterr().out
    assert not list(out.glob("*.png"))


def test_latex_escapes_underscores_and_plus_minus(hand_db, tmp_path):
    out = tmp_path / "out"
    assert main(["--db", hand_db[0], "--format", "latex", "--out", str(out), "--no-plots"]) == 0
    tex = (out / "traversal_slow.tex").read_text()
    assert r"soft\_report mean $\pm$ sd" in tex and "±" not in tex


def test_where_filter_restricts_the_tables(hand_db, tmp_path, capsys):
    out = tmp_path / "out"
    assert (
        main(["--db", hand_db[0], "--out", str(out), "--no-plots", "--where", "scenario = 'fast'"])
        == 0
    )
    assert not (out / "traversal_slow.md").exists()
    assert "(rigid: 2, soft: 2 traversals)" in (out / "traversal_fast.md").read_text()


@pytest.mark.parametrize("where", ["seed = 1; DELETE FROM runs", "nope = 1", "max(seed) = 1"])
def test_bad_filter_exits_2_with_a_message(hand_db, tmp_path, capsys, where):
    assert main(["--db", hand_db[0], "--out", str(tmp_path), "--where", where]) == 2
    err = capsys.readouterr().err
    assert "--where" in err and "Traceback" not in err


def test_missing_database_file_exits_2_and_creates_nothing(tmp_path, capsys):
    missing = tmp_path / "none.db"
    assert main(["--db", f"sqlite:///{missing}", "--out", str(tmp_path / "o")]) == 2
    assert "no database file" in capsys.readouterr().err
    assert not missing.exists()


def test_bad_url_and_bad_format_exit_2(tmp_path, capsys):
    assert main(["--db", "not a url", "--out", str(tmp_path)]) == 2
    with pytest.raises(SystemExit) as exc:
        main(["--format", "html"])
    assert exc.value.code == 2


def test_database_without_rollouts_says_so(tmp_path, capsys):
    url = f"sqlite:///{tmp_path / 'empty.db'}"
    open_db(url).dispose()
    assert main(["--db", url, "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "no rollouts" in err and "Traceback" not in err


def test_filter_matching_nothing_says_so(hand_db, tmp_path, capsys):
    assert main(["--db", hand_db[0], "--out", str(tmp_path), "--where", "seed > 99"]) == 1
    assert "no rollouts match" in capsys.readouterr().err


def _assert_drawn(path: Path) -> None:
    pixels = imread(path)[..., :3]
    assert path.stat().st_size > 5_000  # a blank canvas of a figure's size: under 1 kB
    # Lines, bars and text leave a visible share of dark pixels on the white canvas.
    assert (pixels.min(axis=-1) < 0.6).mean() > 0.005


def test_plots_are_written_per_paired_traversal_and_scenario(hand_db, tmp_path):
    out = tmp_path / "out"
    assert main(["--db", hand_db[0], "--out", str(out)]) == 0
    pngs = {p.name for p in out.glob("*.png")}
    # One paired traversal per scenario, every contact model in it; the lowest seed and
    # index that no contact fell in or diverged from: slow index 0 diverged under rigid
    # seed 0 and index 1 fell under soft seed 1, so slow takes seed 0, index 1.
    assert {f"{kind}_slow_seed0_index1.png" for kind in ("torque", "power", "footfall")} <= pngs
    assert {f"{kind}_fast_seed0_index0.png" for kind in ("torque", "power", "footfall")} <= pngs
    assert {"distributions_slow.png", "distributions_fast.png"} <= pngs
    assert len(pngs) == 8  # no training rows in this record: no training figures
    for name in pngs:
        _assert_drawn(out / name)


def test_named_rollout_is_traced_and_unknown_one_rejected(hand_db, tmp_path):
    out = tmp_path / "out"
    # Rollout 2: rigid seed 0, slow, index 1.
    assert main(["--db", hand_db[0], "--out", str(out), "--rollout", "2"]) == 0
    assert {p.name for p in out.glob("torque_*.png")} == {"torque_slow_seed0_index1.png"}
    assert main(["--db", hand_db[0], "--out", str(out), "--rollout", "999"]) == 2


def test_bad_window_exits_2(hand_db, tmp_path, capsys):
    assert main(["--db", hand_db[0], "--out", str(tmp_path), "--window", "0"]) == 2
    assert "--window" in capsys.readouterr().err


def test_console_script_runs_as_a_process(hand_db, tmp_path):
    out = tmp_path / "out"
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "lunarexp.cli.report",
            "--db",
            hand_db[0],
            "--out",
            str(out),
            "--no-plots",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "## Traversal statistics, scenario 'slow'" in done.stdout
