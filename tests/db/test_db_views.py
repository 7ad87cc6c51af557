"""The documented views show completed work only, joined to the run it belongs to."""

from __future__ import annotations

import pandas as pd
from sqlalchemy import insert

from lunarexp.db import Evaluation, Rollout, Run, open_db


def _run(conn, k: int, contact: str, status: str) -> int:
    table = Run.__table__
    return conn.execute(
        insert(table).returning(table.c.id),
        [
            {
                "config_hash": f"h{k}".ljust(64, "0"),
                "contact": contact,
                "seed": k,
                "status": status,
                "config": {"seed": k},
                "train_physics_hz": 200.0,
            }
        ],
    ).scalar_one()


def _evaluation(conn, run_id: int, ground: str, home: bool, status: str) -> int:
    table = Evaluation.__table__
    return conn.execute(
        insert(table).returning(table.c.id),
        [
            {
                "policy_run_id": run_id,
                "eval_config": {},
                "eval_config_hash": f"{run_id}-{ground}-{home}".ljust(64, "0"),
                "contact": ground,
                "home": home,
                "status": status,
            }
        ],
    ).scalar_one()


def _rollouts(conn, run_id: int, evaluation_id: int | None, n: int) -> list[int]:
    table = Rollout.__table__
    return [
        conn.execute(
            insert(table).returning(table.c.id),
            [
                {
                    "run_id": run_id,
                    "evaluation_id": evaluation_id,
                    "scenario": "slow",
                    "index": i,
                    "mcot": 1.0 + i,
                }
            ],
        ).scalar_one()
        for i in range(n)
    ]


def test_views_hold_completed_evaluations_of_completed_runs(db_url):
    engine = open_db(db_url)
    with engine.begin() as conn:
        done = _run(conn, 0, "rigid", "completed")
        home = _rollouts(conn, done, _evaluation(conn, done, "rigid", True, "completed"), 2)
        cross = _rollouts(conn, done, _evaluation(conn, done, "soft", False, "completed"), 1)
        _rollouts(conn, done, _evaluation(conn, done, "soft_report", False, "running"), 1)
        legacy = _run(conn, 1, "soft", "completed")  # rollouts from before evaluations
        old = _rollouts(conn, legacy, None, 1)
        running = _run(conn, 2, "rigid", "running")
        _rollouts(conn, running, _evaluation(conn, running, "rigid", True, "running"), 1)
        failed = _run(conn, 3, "soft", "failed")
        _rollouts(conn, failed, _evaluation(conn, failed, "soft", True, "completed"), 1)

    homes = pd.read_sql("SELECT * FROM home_rollouts ORDER BY rollout_id", engine)
    assert homes["rollout_id"].tolist() == [*home, *old]
    assert homes["contact"].tolist() == ["rigid", "rigid", "soft"]
    assert homes["seed"].tolist() == [0, 0, 1]
    assert homes["config_hash"].str.startswith("h").all()
    assert homes["train_physics_hz"].tolist() == [200.0] * 3
    assert homes["traversal_index"].tolist() == [0, 1, 0]
    assert homes["mcot"].tolist() == [1.0, 2.0, 1.0]

    evals = pd.read_sql("SELECT * FROM evaluation_rollouts ORDER BY rollout_id", engine)
    assert evals["rollout_id"].tolist() == [*home, *cross]
    assert evals["ground_contact"].tolist() == ["rigid", "rigid", "soft"]
    assert evals["home"].astype(bool).tolist() == [True, True, False]
    assert (evals["contact"] == "rigid").all(), "the policy's training contact"
    engine.dispose()
