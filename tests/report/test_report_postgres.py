"""The report's SQL gives the same tables on PostgreSQL as on SQLite."""

from __future__ import annotations

import pandas as pd
import pytest

from lunarexp.report import build_report, parse_filter


@pytest.mark.postgres
def test_postgres_tables_equal_sqlite(hand_db, pg_hand_db):
    where = "seed IN (0, 1) AND NOT fell"
    on_pg = build_report(pg_hand_db[1], where)
    on_sqlite = build_report(hand_db[1], where)
    for a, b in zip(on_pg.tables, on_sqlite.tables, strict=True):
        assert a.name == b.name
        pd.testing.assert_frame_equal(a.display, b.display)
        pd.testing.assert_frame_equal(a.data, b.data, check_dtype=False)


@pytest.mark.postgres
def test_postgres_config_filter_and_experiments_equal_sqlite(hand_db, pg_hand_db):
    # The config is JSON text on SQLite and JSONB on PostgreSQL; decoded, it filters and
    # hashes to the same families and experiments.
    flt = parse_filter("NOT fell", ["scale.name=quick", "contact.name!=soft_report"])
    on_pg, on_sqlite = build_report(pg_hand_db[1], flt), build_report(hand_db[1], flt)
    assert set(on_sqlite.rollouts["contact"]) == {"rigid", "soft"}
    pd.testing.assert_frame_equal(
        on_pg.selection.runs.drop(columns="config"), on_sqlite.selection.runs.drop(columns="config")
    )
    for a, b in zip(on_pg.tables, on_sqlite.tables, strict=True):
        assert a.notes == b.notes
        pd.testing.assert_frame_equal(a.display, b.display)


@pytest.mark.postgres
def test_postgres_training_curves_equal_sqlite(gait_db, pg_gait_db):
    # train_iterations.extra is JSON on SQLite and JSONB on PostgreSQL: the action noise
    # read out of it is the same.
    from lunarexp.report.runs import training_curves

    with gait_db[1].connect() as a, pg_gait_db[1].connect() as b:
        on_sqlite, on_pg = training_curves(a, [1, 2]), training_curves(b, [1, 2])
    assert on_sqlite["action_std"].notna().sum() == 20
    pd.testing.assert_frame_equal(on_pg, on_sqlite, check_dtype=False)
