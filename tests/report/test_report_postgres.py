"""The report's SQL gives the same tables on PostgreSQL as on SQLite."""

from __future__ import annotations

import pandas as pd
import pytest

from lunarexp.report import build_report


@pytest.mark.postgres
def test_postgres_tables_equal_sqlite(hand_db, pg_hand_db):
    where = "seed IN (0, 1) AND NOT fell"
    on_pg = build_report(pg_hand_db[1], where)
    on_sqlite = build_report(hand_db[1], where)
    for a, b in zip(on_pg.tables, on_sqlite.tables, strict=True):
        assert a.name == b.name
        pd.testing.assert_frame_equal(a.display, b.display)
        pd.testing.assert_frame_equal(a.data, b.data, check_dtype=False)
