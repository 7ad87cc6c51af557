"""Fixture databases for the report tests.

``hand_db``: a record small enough that every table entry is derived by hand in the tests.

- runs: rigid seeds 0 and 1, soft seeds 0 and 1, soft_report seed 0.
- scenario "slow": 2 traversals per run; scenario "fast": 1 traversal per rigid/soft run.
- joint samples, the same in every rollout of a contact, scaled by its factor
  m = 1 (rigid), 2 (soft), 3 (soft_report); two joints, fl_yaw and fl_pitch, two steps:

      step joint    torque_nm  power_mech_w  power_loss_w
      0    fl_yaw     1 m        1 m           0.5 m
      0    fl_pitch  -2 m        1 m           0.5 m
      1    fl_yaw     3 m        3 m           1.0 m
      1    fl_pitch  -4 m        1 m           1.5 m

- foot samples: 12 steps of dt = 0.02 s. Rigid: a trot with period 4 steps, the
  diagonal (fl, rr) in stance on steps 0, 1 (mod 4) and (fr, rl) on steps 2, 3; foot
  x = 0.025 m x step, z = 0 in stance and 0.05 m in swing, slip 0.01 m/s. Soft and
  soft_report: every foot in stance at every step (standing), slip 0.02 m/s.
- per-traversal columns: :data:`DISTANCES_M` and derived energies (see the tests).
"""

from __future__ import annotations

import numpy as np
import pytest
from sqlalchemy import insert

from lunarexp.db import Run, open_db, store_rollout
from lunarexp.robot.model import LEGS

SCALE = {"rigid": 1.0, "soft": 2.0, "soft_report": 3.0}
RUNS = [("rigid", 0), ("rigid", 1), ("soft", 0), ("soft", 1), ("soft_report", 0)]
DT_S = 0.02
FOOT_STEPS = 12

DISTANCES_M = {
    # (contact, seed, scenario): distance of each traversal
    ("rigid", 0, "slow"): [1.0, 3.0],
    ("rigid", 1, "slow"): [3.0, 5.0],
    ("soft", 0, "slow"): [0.0, 2.0],
    ("soft", 1, "slow"): [2.0, 4.0],
    ("soft_report", 0, "slow"): [6.0, 6.0],
    ("rigid", 0, "fast"): [10.0],
    ("rigid", 1, "fast"): [12.0],
    ("soft", 0, "fast"): [9.0],
    ("soft", 1, "fast"): [11.0],
}


def total_energy_j(distance_m: float) -> float:
    """Fixture rule for a traversal's total energy: 100 J + 10 J per metre."""
    return 100.0 + 10.0 * distance_m


def joint_arrays(scale: float) -> dict[str, np.ndarray]:
    return {
        "step": np.array([0, 0, 1, 1]),
        "joint": np.array(["fl_yaw", "fl_pitch"] * 2, dtype=object),
        "joint_kind": np.array(["yaw", "pitch"] * 2, dtype=object),
        "torque_nm": scale * np.array([1.0, -2.0, 3.0, -4.0]),
        "qdot_rad_s": np.array([1.0, -0.5, 1.0, -0.25]),
        "power_mech_w": scale * np.array([1.0, 1.0, 3.0, 1.0]),
        "power_loss_w": scale * np.array([0.5, 0.5, 1.0, 1.5]),
    }


def foot_arrays(contact_model: str) -> dict[str, np.ndarray]:
    steps = np.arange(FOOT_STEPS)
    phase = steps % 4
    stance = {"fl": phase < 2, "rr": phase < 2, "fr": phase >= 2, "rl": phase >= 2}
    rows = {k: [] for k in ("step", "foot", "contact", "normal_force_n", "slip_speed_m_s",
                            "foot_x_m", "foot_y_m", "foot_z_m")}
    for t in steps:
        for leg in LEGS:
            down = bool(stance[leg][t]) if contact_model == "rigid" else True
            rows["step"].append(t)
            rows["foot"].append(f"{leg}_foot")
            rows["contact"].append(down)
            rows["normal_force_n"].append(5.0 if down else 0.0)
            rows["slip_speed_m_s"].append(0.01 if contact_model == "rigid" else 0.02)
            rows["foot_x_m"].append(0.025 * t)
            rows["foot_y_m"].append(0.0)
            rows["foot_z_m"].append(0.0 if down else 0.05)
    out = {k: np.array(v) for k, v in rows.items()}
    out["foot"] = out["foot"].astype(object)
    return out


def add_run(engine, contact: str, seed: int, tag: str = "") -> int:
    with engine.begin() as conn:
        return conn.execute(
            insert(Run.__table__).returning(Run.__table__.c.id),
            [{"config_hash": f"{contact}-{seed}{tag}", "contact": contact, "seed": seed,
              "status": "completed", "config": {}}],
        ).scalar_one()


def build_hand_db(url: str):
    engine = open_db(url)
    for contact, seed in RUNS:
        run_id = add_run(engine, contact, seed)
        for scenario in ("slow", "fast"):
            for index, distance in enumerate(DISTANCES_M.get((contact, seed, scenario), [])):
                row = {
                    "run_id": run_id, "scenario": scenario, "index": index,
                    "eval_seed": 1000 + seed, "dt_s": DT_S, "duration_s": FOOT_STEPS * DT_S,
                    "distance_m": distance, "total_energy_j": total_energy_j(distance),
                    "mech_energy_j": 1.0, "mcot": 0.5 * SCALE[contact],
                    "tracking_error": 0.1 * SCALE[contact], "net_tracking_error": 0.05,
                    "fell": contact == "soft" and seed == 1 and index == 1,
                    # Rigid seed 0 slow: one of two diverged; soft_report's are pre-v3 (NULL).
                    "diverged": (None if contact == "soft_report"
                                 else contact == "rigid" and seed == 0 and index == 0
                                 and scenario == "slow"),
                }
                store_rollout(engine, row, joint_arrays(SCALE[contact]), foot_arrays(contact))
    return engine


@pytest.fixture
def hand_db(tmp_path):
    url = f"sqlite:///{tmp_path / 'hand.db'}"
    engine = build_hand_db(url)
    yield url, engine
    engine.dispose()


def build_random_db(url: str, seed: int = 0, steps: int = 20):
    """Random samples (negative torques and powers, a few NULLs) for SQL-vs-pandas checks."""
    rng = np.random.default_rng(seed)
    engine = open_db(url)
    joints = [f"{leg}_{kind}" for leg in LEGS for kind in ("yaw", "pitch", "knee")]
    for contact in ("rigid", "soft"):
        for run_seed in (0, 1, 2):
            run_id = add_run(engine, contact, run_seed, tag="-random")
            for scenario in ("slow", "fast"):
                for index in range(2):
                    n = steps * len(joints)
                    loss = rng.gamma(2.0, 0.5, n)
                    loss[rng.random(n) < 0.02] = np.nan
                    samples = {
                        "step": np.repeat(np.arange(steps), len(joints)),
                        "joint": np.tile(np.array(joints, dtype=object), steps),
                        "joint_kind": np.tile(np.array(["yaw", "pitch", "knee"] * 4, dtype=object), steps),
                        "torque_nm": rng.normal(0.3, 1.0, n),
                        "qdot_rad_s": rng.normal(0.0, 1.0, n),
                        "power_mech_w": np.maximum(rng.normal(0.2, 1.0, n), 0.0),
                        "power_loss_w": loss,
                    }
                    distance = rng.uniform(5, 10)
                    row = {"run_id": run_id, "scenario": scenario, "index": index,
                           "eval_seed": 7 * run_seed, "dt_s": DT_S, "duration_s": steps * DT_S,
                           "distance_m": distance, "total_energy_j": rng.uniform(300, 400),
                           "mech_energy_j": rng.uniform(50, 60), "mcot": rng.uniform(0.4, 0.6),
                           "tracking_error": rng.uniform(0, 0.2), "net_tracking_error": 0.1,
                           "fell": bool(rng.random() < 0.3)}
                    store_rollout(engine, row, samples)
    return engine


@pytest.fixture
def random_db(tmp_path):
    url = f"sqlite:///{tmp_path / 'random.db'}"
    engine = build_random_db(url)
    yield url, engine
    engine.dispose()


@pytest.fixture
def pg_hand_db(pg_url):
    engine = build_hand_db(pg_url)
    yield pg_url, engine
    engine.dispose()
