"""``import lunarexp`` sets libgomp's spin count before torch loads it, unless the user chose
how OpenMP threads wait (lunarexp/__init__.py gives the measured reason)."""

import os
import subprocess
import sys

import pytest

PROBE = (
    "import lunarexp, os; "
    "print(os.environ.get('GOMP_SPINCOUNT'), os.environ.get('OMP_WAIT_POLICY'))"
)


def _probe(code: str = PROBE, **env_vars: str) -> str:
    """``code``'s output in a fresh interpreter, neither variable set but for ``env_vars``."""
    env = {k: v for k, v in os.environ.items() if k not in ("GOMP_SPINCOUNT", "OMP_WAIT_POLICY")}
    env.update(env_vars)
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return out.stdout.strip()


def test_default_is_a_short_spin():
    assert _probe() == "10000 None"


@pytest.mark.parametrize(
    ("env_vars", "seen"),
    [
        ({"OMP_WAIT_POLICY": "PASSIVE"}, "None PASSIVE"),
        ({"OMP_WAIT_POLICY": "ACTIVE"}, "None ACTIVE"),
        ({"GOMP_SPINCOUNT": "0"}, "0 None"),
    ],
)
def test_the_users_choice_wins(env_vars, seen):
    assert _probe(**env_vars) == seen


def test_it_is_set_before_torch_loads_libgomp():
    """lunarexp's ``__init__`` sets the variable without importing torch or numba, so
    libgomp is not loaded yet when it does."""
    code = "import lunarexp, sys; print('torch' in sys.modules, 'numba' in sys.modules)"
    assert _probe(code) == "False False"
