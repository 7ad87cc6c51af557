"""A tiny real record to replay: a rigid and a soft run of one seed, trained one PPO
iteration each (too few for a transfer between them), each evaluated on 2 traversals per
scenario (slow 50 steps, fast 25 steps)."""

from __future__ import annotations

import pytest

TINY = [
    "scale.num_envs=4",
    "scale.iterations=1",
    "ppo.num_steps_per_env=4",
    "scale.eval_traversals=2",
    "scale.eval_duration_scale=0.02",
    "runtime.progress=false",
]


@pytest.fixture(scope="session")
def gl_backend():
    """The offscreen backend, or a skip that says why none loads."""
    from lunarexp.render.renderer import RenderUnavailable, check_rendering

    try:
        return check_rendering()
    except RenderUnavailable as exc:
        pytest.skip(f"no GL backend can render offscreen here: {exc}")


@pytest.fixture(scope="session")
def tiny_record(tmp_path_factory):
    """(database URL, {contact: run id}) after the real pipeline ran."""
    from sqlalchemy import select

    from lunarexp.config import compose
    from lunarexp.db import Run, open_db
    from lunarexp.pipeline import run_experiment

    root = tmp_path_factory.mktemp("record")
    url = f"sqlite:///{root}/runs.db"
    engine = open_db(url)
    try:
        for contact in ("rigid", "soft"):
            run_experiment(
                compose(
                    [f"contact={contact}", f"db.url={url}", f"results_dir={root}/results", *TINY]
                ),
                engine=engine,
            )
        with engine.connect() as conn:
            runs = dict(conn.execute(select(Run.contact, Run.id)).all())
    finally:
        engine.dispose()
    assert set(runs) == {"rigid", "soft"}
    return url, runs
