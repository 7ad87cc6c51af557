"""steady_window: the window of least stride-period variance, derived by hand on short traces."""

import numpy as np
import pytest

from lunarexp.analysis.steady import steady_window, strides

DT = 0.1


def trace(touchdowns, n_steps, stance_steps=2):
    """One foot, (T, 1): stance for ``stance_steps`` samples from each touchdown step."""
    c = np.zeros((n_steps, 1), dtype=bool)
    for td in touchdowns:
        c[td : td + stance_steps, 0] = True
    return c


# Irregular strides 5->8->14->16 (periods 3, 6, 2 steps), then every 5 steps from 16.
IRREGULAR = trace([5, 8, 14, 16, *range(21, 80, 5)], 80)


def test_strides_run_from_touchdown_to_next_touchdown():
    begin, end = strides(trace([5, 8, 14], 20))
    assert begin.tolist() == [5, 8] and end.tolist() == [8, 14]


def test_window_starts_after_the_last_irregular_stride():
    # A 20-step window [s, s + 20) holds the strides with begin >= s and end < s + 20.
    # s <= 14 holds (14, 16), period 2 among periods 5; s = 15 holds (16, 21), (21, 26),
    # (26, 31): all 5 steps, variance 0, the least; the earliest such start wins.
    window = steady_window([IRREGULAR], DT, window_s=2.0, skip_s=0.3)
    assert (window.start_step, window.stop_step) == (15, 35)
    assert window.stride_period_sd_s == (0.0,)


def test_traces_share_one_window():
    # A regular trace (every 5 steps from 1) has variance 0 everywhere: the irregular
    # trace alone decides, as above.
    regular = trace(range(1, 80, 5), 80)
    window = steady_window([regular, IRREGULAR], DT, window_s=2.0, skip_s=0.3)
    assert (window.start_step, window.stop_step) == (15, 35)


def test_without_strides_the_window_starts_at_skip():
    standing = np.ones((80, 4), dtype=bool)
    window = steady_window([standing], DT, window_s=2.0, skip_s=0.3)
    assert (window.start_step, window.stop_step) == (3, 23)
    assert np.isnan(window.stride_period_sd_s[0])


def test_skip_gives_way_so_that_a_full_window_fits():
    window = steady_window([np.ones((30, 4), dtype=bool)], DT, window_s=2.0, skip_s=2.0)
    assert (window.start_step, window.stop_step) == (10, 30)


def test_a_trace_shorter_than_the_window_is_shown_whole():
    window = steady_window(
        [np.ones((10, 4), dtype=bool), np.ones((50, 4), dtype=bool)], DT, window_s=2.0
    )
    assert (window.start_step, window.stop_step) == (0, 10)


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError):
        steady_window([], DT)
    with pytest.raises(ValueError):
        steady_window([IRREGULAR], 0.0)
    with pytest.raises(ValueError, match="bool"):
        strides(np.zeros((10, 4)))
