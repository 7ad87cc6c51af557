"""The transfer matrix and the soil sensitivity (``lunarexp-report --matrix`` / ``--zeta``)
on a record built here row by row; every number derived by hand.

Runs: rigid seed 0 (R0), rigid seed 1 (R1), soft seed 0 (S0, zeta 2.08e5). Scenario
"slow", traversals 0 and 1 in every evaluation. Total energy (J) per traversal:

    R0 home (rigid) 100, 120 | R0 on soft 200, 230 | R0 at friction 0.6 (not a cell) 1, 1
    R1 home (rigid) 140, 160 | R1 on soft 250, 270
    S0 home (soft)  300, 340 | S0 on rigid 180, 200 | S0 at zeta 1e6 400, 420
    S0 on soft_report (zeta 2.15e7) 500, 520 | S0 on rigid, failed evaluation: 9, 9
    S0 on rft3d (3D-RFT, its zeta is xi_n 5.95e5) 600, 640

Falls: R1 home traversal 1 only. Soft foot samples: sinkage 0.01 and 0.03 m and one foot
out of the soil (0), so every granular traversal has a mean sinkage of 0.02 m.
"""

from __future__ import annotations

import pytest
from sqlalchemy import insert

from lunarexp.cli.report import main
from lunarexp.db import open_db
from lunarexp.db.models import Evaluation, FootSample, Rollout, Run
from lunarexp.report.cross import cross_rollouts, transfer_report, zeta_report

T_975_1DF = 12.7062047  # Student t, 97.5 % quantile, 1 degree of freedom (tables)

SOFT = {"name": "soft", "kind": "rft", "zeta": 2.08e5}
RIGID = {"name": "rigid", "kind": "rigid"}


def _config(contact: dict) -> dict:
    return {"contact": dict(contact)}


EVALUATIONS = [
    # (run key, contact config, overrides, home, status, energies of traversals 0 and 1)
    ("R0", RIGID, None, True, "completed", (100, 120)),
    ("R0", SOFT, ["contact=soft"], False, "completed", (200, 230)),
    ("R0", RIGID, ["eval.friction=0.6"], False, "completed", (1, 1)),
    ("R1", RIGID, None, True, "completed", (140, 160)),
    ("R1", SOFT, ["contact=soft"], False, "completed", (250, 270)),
    ("S0", SOFT, None, True, "completed", (300, 340)),
    ("S0", RIGID, ["contact=rigid"], False, "completed", (180, 200)),
    ("S0", {**SOFT, "zeta": 1e6}, ["contact.zeta=1e6"], False, "completed", (400, 420)),
    (
        "S0",
        {"name": "soft_report", "kind": "rft", "zeta": 2.15e7},
        ["contact=soft_report"],
        False,
        "completed",
        (500, 520),
    ),
    ("S0", RIGID, ["contact=rigid", "scale.eval_traversals=2"], False, "failed", (9, 9)),
    (
        "S0",
        {"name": "rft3d", "kind": "rft3d", "zeta": 5.95e5},
        ["contact=rft3d"],
        False,
        "completed",
        (600, 640),
    ),
]


def build_cross_db(url: str):
    engine = open_db(url)
    with engine.begin() as conn:
        runs = {}
        for key, contact, seed in (("R0", RIGID, 0), ("R1", RIGID, 1), ("S0", SOFT, 0)):
            runs[key] = conn.execute(
                insert(Run.__table__).returning(Run.__table__.c.id),
                [
                    {
                        "config_hash": key,
                        "contact": contact["name"],
                        "seed": seed,
                        "status": "completed",
                        "config": _config(contact),
                    }
                ],
            ).scalar_one()
        for n, (key, contact, overrides, home, status, energies) in enumerate(EVALUATIONS):
            eid = conn.execute(
                insert(Evaluation.__table__).returning(Evaluation.__table__.c.id),
                [
                    {
                        "policy_run_id": runs[key],
                        "eval_config": _config(contact),
                        "eval_config_hash": f"h{n}",
                        "contact": contact["name"],
                        "home": home,
                        "overrides": overrides,
                        "status": status,
                    }
                ],
            ).scalar_one()
            for index, energy in enumerate(energies):
                rid = conn.execute(
                    insert(Rollout.__table__).returning(Rollout.__table__.c.id),
                    [
                        {
                            "run_id": runs[key],
                            "evaluation_id": eid,
                            "scenario": "slow",
                            "index": index,
                            "dt_s": 0.02,
                            "duration_s": 0.02,
                            "total_energy_j": float(energy),
                            "mcot": energy / 100.0,
                            "net_tracking_error": 0.1 * (index + 1),
                            "fell": key == "R1" and home and index == 1,
                        }
                    ],
                ).scalar_one()
                if contact["kind"] != "rigid":
                    conn.execute(
                        insert(FootSample.__table__),
                        [
                            {"rollout_id": rid, "step": 0, "foot": foot, "sinkage_m": depth}
                            for foot, depth in (
                                ("fl_foot", 0.01),
                                ("fr_foot", 0.03),
                                ("rl_foot", 0.0),
                            )
                        ],
                    )
    return engine, runs


@pytest.fixture
def cross_db(tmp_path):
    url = f"sqlite:///{tmp_path / 'cross.db'}"
    engine, runs = build_cross_db(url)
    yield url, engine, runs
    engine.dispose()


def _cell(table, trained, evaluated, metric="total_energy_j"):
    data = table.data
    row = data[
        (data["trained_on"] == trained)
        & (data["evaluated_on"] == evaluated)
        & (data["metric"] == metric)
    ]
    assert len(row) == 1
    return row.iloc[0]


def test_matrix_cells_are_means_over_seeds_with_t_intervals(cross_db):
    (table,), figures = transfer_report(cross_rollouts(cross_db[1]))
    assert table.name == "transfer_slow" and [f.name for f in figures] == ["transfer_slow"]
    # Rigid on rigid: per-policy means 110 (R0) and 150 (R1): mean 130, sd 28.28, se 20,
    # 130 +- 12.706 x 20 = [-124.1, 384.1]. The friction-0.6 evaluation is not a cell.
    c = _cell(table, "rigid", "rigid")
    assert (c["policies"], c["mean"], c["interval_over"]) == (2, 130.0, "seeds")
    assert (c["ci_low"], c["ci_high"]) == pytest.approx(
        (130 - T_975_1DF * 20, 130 + T_975_1DF * 20)
    )
    # Rigid on soft: 215 and 260, mean 237.5; against home, per policy +105 and +110:
    # mean 107.5, sd 3.536, se 2.5: 107.5 +- 31.77.
    c = _cell(table, "rigid", "soft")
    assert c["mean"] == 237.5 and c["diff"] == pytest.approx(107.5)
    assert (c["diff_low"], c["diff_high"]) == pytest.approx(
        (107.5 - T_975_1DF * 2.5, 107.5 + T_975_1DF * 2.5)
    )
    # Falls on rigid: R0 0 of 2, R1 1 of 2: mean 0.25.
    assert _cell(table, "rigid", "rigid", "fell")["mean"] == 0.25


def test_one_policy_cells_take_their_interval_over_paired_traversals(cross_db):
    (table,), _ = transfer_report(cross_rollouts(cross_db[1]))
    # Soft on rigid (S0 only; the failed evaluation's rollouts left out): 180, 200 against
    # home 300, 340 by index: -120, -140, mean -130, sd 14.14, se 10: -130 +- 127.06.
    c = _cell(table, "soft", "rigid")
    assert (c["mean"], c["interval_over"], c["diff_over"]) == (190.0, "trav.", "trav.")
    assert (c["diff"], c["diff_low"], c["diff_high"]) == pytest.approx(
        (-130.0, -130 - T_975_1DF * 10, -130 + T_975_1DF * 10)
    )
    # Ground-only overrides are cells: soft_report is a column; the zeta override is not.
    assert set(table.data["evaluated_on"]) == {"rigid", "soft", "soft_report", "rft3d"}
    assert (
        table.display.loc[("soft", "Total energy (J, per traversal)"), "on rigid - home"]
        == "-130 [-257, -2.94] trav."
    )
    assert table.notes and "trav." in table.notes[0]


def test_zeta_points_follow_each_policy_with_presets_named(cross_db):
    (table,), (figure,) = zeta_report(cross_rollouts(cross_db[1]))
    data = table.data.set_index(["policy", "eval_zeta"])
    s0 = data.loc["run 3: soft, seed 0"]
    # Home at the soft preset's 2.08e5 (300, 340), the zeta override 1e6 (400, 420, no
    # preset), soft_report at 2.15e7 (500, 520).
    assert s0["total_energy_j"].to_dict() == {2.08e5: 320.0, 1e6: 410.0, 2.15e7: 510.0}
    assert s0["preset"].to_dict() == {2.08e5: "soft", 1e6: "", 2.15e7: "soft_report"}
    # Mean sinkage of the feet in the soil: (0.01 + 0.03) / 2; the foot at 0 is out of it.
    assert s0["mean_sinkage_m"].tolist() == pytest.approx([0.02] * 3)
    # The rigid-trained policies walked the soil at 2.08e5 only; rigid ground has no zeta.
    assert data.loc["run 1: rigid, seed 0", "total_energy_j"].to_dict() == {2.08e5: 215.0}
    # 3D-RFT's zeta is another quantity (xi_n): its point is a line of its own, never
    # joined to the policy's Li-RFT points.
    assert data.loc["run 3: soft, seed 0, on rft3d", "total_energy_j"].to_dict() == {5.95e5: 620.0}
    assert len(data) == 6 and figure.kind == "zeta"
    assert all(ax.get_xscale() == "log" for ax in figure.figure.axes)


def test_cli_matrix_and_zeta_print_and_write_their_tables(cross_db, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["--db", cross_db[0], "--out", str(out), "--matrix", "--zeta"]) == 0
    printed = capsys.readouterr().out
    assert "Transfer matrix, scenario 'slow'" in printed and "Soil sensitivity" in printed
    assert sorted(p.name for p in out.iterdir()) == [
        "transfer_slow.md",
        "transfer_slow.png",
        "zeta_slow.md",
        "zeta_slow.png",
    ]


def test_cli_matrix_on_a_record_without_rollouts_has_nothing_to_report(tmp_path, capsys):
    url = f"sqlite:///{tmp_path / 'empty.db'}"
    open_db(url).dispose()
    assert main(["--db", url, "--out", str(tmp_path / "o"), "--matrix"]) == 1
    assert "nothing to report" in capsys.readouterr().err


@pytest.mark.postgres
def test_postgres_gives_the_same_matrix_and_zeta_points(pg_url, tmp_path):
    sqlite_engine, _ = build_cross_db(f"sqlite:///{tmp_path / 'cross.db'}")
    pg_engine, _ = build_cross_db(pg_url)
    try:
        for report in (transfer_report, zeta_report):
            (lite,), _ = report(cross_rollouts(sqlite_engine), plots=False)
            (pg,), _ = report(cross_rollouts(pg_engine), plots=False)
            assert lite.display.equals(pg.display)
    finally:
        sqlite_engine.dispose()
        pg_engine.dispose()


def test_page_shows_the_matrix_and_the_zeta_figure(cross_db, tmp_path):
    out = tmp_path / "out"
    assert main(["--db", cross_db[0], "--out", str(out), "--html", "--no-plots"]) == 0
    text = (out / "report.html").read_text(encoding="utf-8")
    assert '<section id="transfer">' in text and '<section id="zeta">' in text
    assert 'id="figure-transfer_slow"' in text and 'id="figure-zeta_slow"' in text
