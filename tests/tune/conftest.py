"""Fixtures for the tuner tests: a SQLite results database and a tiny run scale in tmp_path.

Tiny = the smoke preset cut to 2 iterations and one very short traversal per scenario:
each run takes seconds; a trial (rigid + soft run) about 10-20 s on 2 cores.
"""

from __future__ import annotations

import pytest

TINY = ("scale.iterations=2", "scale.eval_traversals=1", "scale.eval_duration_scale=0.02")


def tiny_overrides(root) -> tuple[str, ...]:
    return (*TINY, f"results_dir={root / 'results'}")


@pytest.fixture
def db_url(tmp_path) -> str:
    return f"sqlite:///{tmp_path / 'lunarexp.db'}"
