"""lunarexp-view: the headless branch and the keyboard command (the viewer itself needs a
display and is not tested here)."""

from __future__ import annotations

import numpy as np

from lunarexp.cli import view


def test_view_without_a_display_says_so_and_exits_2(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    code = view.main(["--db", "sqlite:////nonexistent/runs.db", "--run", "1"])
    err = capsys.readouterr().err
    assert code == 2
    assert "no display" in err and "use lunarexp-video instead" in err


def test_keys_step_the_command_by_a_tenth_of_its_range_and_clip_it():
    keys = view.KeyboardCommand(np.array([1.0, 1.0, 0.75]))
    keys.on_key(265)  # up: vx + 0.1
    keys.on_key(263)  # left: vy + 0.1
    keys.on_key(69)  # E: yaw rate - 0.075
    np.testing.assert_allclose(keys.value(), [0.1, 0.1, -0.075])
    for _ in range(30):
        keys.on_key(264)  # down, past the limit
    assert keys.value()[0] == -1.0
    keys.on_key(32)  # space: stop
    np.testing.assert_array_equal(keys.value(), np.zeros(3))
