"""Progress bars in a log file are timed lines, not one line of carriage returns
(lunarexp.progress)."""

from __future__ import annotations

import io

from lunarexp import progress


def test_a_bar_written_to_a_log_file_is_separate_lines(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr(progress.sys, "stderr", log)
    monkeypatch.setattr(progress, "LOG_INTERVAL_S", 0.0)
    bar = progress.progress_bar(3, "train rigid", unit="it")
    bar.mininterval = bar.maxinterval = 0.0
    for _ in range(3):
        bar.update(1)
    bar.close()
    text = log.getvalue()
    assert "\r" not in text
    lines = text.strip().splitlines()
    assert len(lines) >= 2 and all(line.startswith("train rigid") for line in lines)
    assert "3/3" in lines[-1]


def test_a_disabled_bar_writes_nothing(monkeypatch):
    log = io.StringIO()
    monkeypatch.setattr(progress.sys, "stderr", log)
    bar = progress.progress_bar(3, "evaluate", enabled=False)
    bar.update(3)
    bar.close()
    assert log.getvalue() == ""
