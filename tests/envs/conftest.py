"""Shared set-up of the environment tests: few envs, one thread each for MuJoCo and numba.

The RFT kernel is deterministic in its thread count (lunarexp.contact.rft_kernel), and on a
shared 2-core machine waking numba's OpenMP team costs more than the kernel itself for a
handful of feet (measured 7.9 ms vs 0.3 ms per call for 8 feet), so tests run it serially.
"""

from __future__ import annotations

import numba
import pytest

from lunarexp.config import compose


@pytest.fixture(autouse=True)
def _serial_numba():
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(previous)


def env_cfg(*overrides: str):
    """A composed config with one simulation thread (tests use few envs)."""
    return compose(["runtime.sim_threads=1", *overrides])
