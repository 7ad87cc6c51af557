"""Fixture databases for the report tests.

``hand_db``: a record small enough that every table entry is derived by hand in the tests.

- runs: rigid seeds 0 and 1, soft seeds 0 and 1, soft_report seed 0; one experiment
  family (configs: :func:`run_config`, scale quick).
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
    rows = {
        k: []
        for k in (
            "step",
            "foot",
            "contact",
            "normal_force_n",
            "slip_speed_m_s",
            "foot_x_m",
            "foot_y_m",
            "foot_z_m",
        )
    }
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


def run_config(contact: str, seed: int, scale: str = "quick", **extra) -> dict:
    """A stored config as small as the report reads: seed, contact (rigid, or Li's RFT for
    the soft presets) and scale name, plus ``extra`` top-level groups."""
    kind = "rigid" if contact == "rigid" else "rft"
    return {
        "seed": seed,
        "contact": {"name": contact, "kind": kind},
        "scale": {"name": scale},
        **extra,
    }


def add_run(engine, contact: str, seed: int, tag: str = "", config: dict | None = None) -> int:
    with engine.begin() as conn:
        return conn.execute(
            insert(Run.__table__).returning(Run.__table__.c.id),
            [
                {
                    "config_hash": f"{contact}-{seed}{tag}",
                    "contact": contact,
                    "seed": seed,
                    "status": "completed",
                    "config": config or run_config(contact, seed),
                }
            ],
        ).scalar_one()


def build_hand_db(url: str):
    engine = open_db(url)
    for contact, seed in RUNS:
        run_id = add_run(engine, contact, seed)
        for scenario in ("slow", "fast"):
            for index, distance in enumerate(DISTANCES_M.get((contact, seed, scenario), [])):
                row = {
                    "run_id": run_id,
                    "scenario": scenario,
                    "index": index,
                    "eval_seed": 1000 + seed,
                    "dt_s": DT_S,
                    "duration_s": FOOT_STEPS * DT_S,
                    "distance_m": distance,
                    "total_energy_j": total_energy_j(distance),
                    "mech_energy_j": 1.0,
                    "mcot": 0.5 * SCALE[contact],
                    "tracking_error": 0.1 * SCALE[contact],
                    "net_tracking_error": 0.05,
                    "fell": contact == "soft" and seed == 1 and index == 1,
                    # Rigid seed 0 slow: one of two diverged; soft_report's are pre-v3 (NULL).
                    "diverged": (
                        None
                        if contact == "soft_report"
                        else contact == "rigid" and seed == 0 and index == 0 and scenario == "slow"
                    ),
                }
                store_rollout(engine, row, joint_arrays(SCALE[contact]), foot_arrays(contact))
    return engine


@pytest.fixture
def hand_db(tmp_path):
    url = f"sqlite:///{tmp_path / 'hand.db'}"
    engine = build_hand_db(url)
    yield url, engine
    engine.dispose()


@pytest.fixture
def record_of(tmp_path):
    """Builds small records: ``record_of(runs)`` with ``runs`` a list of (contact, seed,
    stored config, slow-traversal distances in m) gives ``(url, engine)``; each traversal
    has the hand record's samples (:func:`joint_arrays`, :func:`foot_arrays`) and its
    energy by :func:`total_energy_j`. Run ids follow the list (1, 2, ...)."""
    engines = []

    def build(runs, name: str = "record"):
        url = f"sqlite:///{tmp_path / f'{name}.db'}"
        engine = open_db(url)
        engines.append(engine)
        for n, (contact, seed, config, distances_m) in enumerate(runs):
            run_id = add_run(engine, contact, seed, tag=f"-{n}", config=config)
            for index, distance in enumerate(distances_m):
                row = {
                    "run_id": run_id,
                    "scenario": "slow",
                    "index": index,
                    "eval_seed": 1000 + seed,
                    "dt_s": DT_S,
                    "duration_s": FOOT_STEPS * DT_S,
                    "distance_m": distance,
                    "total_energy_j": total_energy_j(distance),
                    "mech_energy_j": 1.0,
                    "mcot": 0.5,
                    "tracking_error": 0.1,
                    "net_tracking_error": 0.05,
                    "fell": False,
                    "diverged": False,
                }
                store_rollout(
                    engine, row, joint_arrays(SCALE.get(contact, 1.0)), foot_arrays(contact)
                )
        return url, engine

    yield build
    for engine in engines:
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
                        "joint_kind": np.tile(
                            np.array(["yaw", "pitch", "knee"] * 4, dtype=object), steps
                        ),
                        "torque_nm": rng.normal(0.3, 1.0, n),
                        "qdot_rad_s": rng.normal(0.0, 1.0, n),
                        "power_mech_w": np.maximum(rng.normal(0.2, 1.0, n), 0.0),
                        "power_loss_w": loss,
                    }
                    distance = rng.uniform(5, 10)
                    row = {
                        "run_id": run_id,
                        "scenario": scenario,
                        "index": index,
                        "eval_seed": 7 * run_seed,
                        "dt_s": DT_S,
                        "duration_s": steps * DT_S,
                        "distance_m": distance,
                        "total_energy_j": rng.uniform(300, 400),
                        "mech_energy_j": rng.uniform(50, 60),
                        "mcot": rng.uniform(0.4, 0.6),
                        "tracking_error": rng.uniform(0, 0.2),
                        "net_tracking_error": 0.1,
                        "fell": bool(rng.random() < 0.3),
                    }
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


# --- a record with real-looking gaits, training curves and a failed run ----------------

GAIT_DT_S = 0.02
GAIT_STEPS = 500  # 10 s
GAIT = {
    # contact: (stride period s, duty factor); trot (fl, rr) then (fr, rl) half a period later
    "rigid": (0.5, 0.6),
    "soft": (0.7, 0.8),
}
IRREGULAR_TOUCHDOWNS_S = (0.0, 0.3, 0.9, 1.2, 1.9, 2.3)
"""fl touchdowns before the regular gait starts at 2.6 s (the partner feet follow)."""
GAIT_START_S = 2.6
GAIT_FELL = ("rigid", "slow", 0)
"""(contact, scenario, index) of the traversal that falls, at 6 s."""


def gait_touchdowns_s(period_s: float) -> np.ndarray:
    """fl touchdown times of the gait fixture: irregular, then every period from 2.6 s."""
    regular = np.arange(GAIT_START_S, GAIT_STEPS * GAIT_DT_S, period_s)
    return np.concatenate([IRREGULAR_TOUCHDOWNS_S, regular])


def gait_arrays(contact_model: str, n_steps: int) -> tuple[dict, dict]:
    period_s, duty = GAIT[contact_model]
    t = np.arange(n_steps) * GAIT_DT_S
    stance = {}
    for leg, shift in (("fl", 0.0), ("rr", 0.0), ("fr", 0.5), ("rl", 0.5)):
        down = np.zeros(n_steps, dtype=bool)
        for td in gait_touchdowns_s(period_s) + shift * period_s:
            down |= (t >= td) & (t < td + duty * period_s)
        stance[leg] = down
    phase = 2 * np.pi * t / period_s
    joint_cols = {
        k: []
        for k in (
            "step",
            "joint",
            "joint_kind",
            "torque_nm",
            "qdot_rad_s",
            "power_mech_w",
            "power_loss_w",
        )
    }
    shapes = {"yaw": (0.0, 0.2), "pitch": (-1.0, 0.5), "knee": (-0.3, 0.8)}  # offset, amplitude
    for j, leg in enumerate(LEGS):
        for kind, (offset, amp) in shapes.items():
            torque = offset + amp * np.sin(phase + j * np.pi / 2)
            qdot = np.cos(phase + j * np.pi / 2)
            joint_cols["step"].append(np.arange(n_steps))
            joint_cols["joint"].append(np.full(n_steps, f"{leg}_{kind}", dtype=object))
            joint_cols["joint_kind"].append(np.full(n_steps, kind, dtype=object))
            joint_cols["torque_nm"].append(torque)
            joint_cols["qdot_rad_s"].append(qdot)
            joint_cols["power_mech_w"].append(np.maximum(torque * qdot, 0.0))
            joint_cols["power_loss_w"].append(0.1 * torque**2)
    joints = {k: np.concatenate(v) for k, v in joint_cols.items()}
    foot_cols = {
        k: []
        for k in (
            "step",
            "foot",
            "contact",
            "normal_force_n",
            "slip_speed_m_s",
            "foot_x_m",
            "foot_y_m",
            "foot_z_m",
        )
    }
    for leg in LEGS:
        down = stance[leg]
        foot_cols["step"].append(np.arange(n_steps))
        foot_cols["foot"].append(np.full(n_steps, f"{leg}_foot", dtype=object))
        foot_cols["contact"].append(down)
        foot_cols["normal_force_n"].append(np.where(down, 5.0, 0.0))
        foot_cols["slip_speed_m_s"].append(np.full(n_steps, 0.01))
        foot_cols["foot_x_m"].append(0.2 * t)
        foot_cols["foot_y_m"].append(np.zeros(n_steps))
        foot_cols["foot_z_m"].append(np.where(down, 0.0, 0.03))
    feet = {k: np.concatenate(v) for k, v in foot_cols.items()}
    return joints, feet


def build_gait_db(url: str):
    """Rigid run 1 and its soft twin run 2 (seed 0), 2 slow and 1 fast traversals each of
    10 s with the trots of :data:`GAIT`, 20 training iterations (the soft run from 8), and
    a failed rigid run 3 (seed 1) without rollouts."""
    from lunarexp.db import write_iteration

    engine = open_db(url)
    versions = {"torch": "2.13.0", "mujoco": "4.0.1"}
    runs = {}
    with engine.begin() as conn:
        for contact, seed, status, parent, error in (
            ("rigid", 0, "completed", None, None),
            ("soft", 0, "completed", 1, None),
            (
                "rigid",
                1,
                "failed",
                None,
                "RuntimeError: simulation diverged\nTraceback (most recent call last):\n  ...",
            ),
        ):
            kind = "rft" if contact == "soft" else "mujoco"
            config = {
                "seed": seed,
                "contact": {"name": contact, "kind": kind},
                "scale": {"name": "quick", "iterations": 20},
            }
            runs[(contact, seed)] = conn.execute(
                insert(Run.__table__).returning(Run.__table__.c.id),
                [
                    {
                        "config_hash": f"gait-{contact}-{seed}",
                        "contact": contact,
                        "seed": seed,
                        "status": status,
                        "config": config,
                        "parent_run_id": parent,
                        "error": error,
                        "code_version": "abc123",
                        "package_versions": versions,
                    }
                ],
            ).scalar_one()
    for (contact, seed), run_id in runs.items():
        if seed != 0:
            continue
        for it in range(8 if contact == "soft" else 0, 20):
            write_iteration(
                engine,
                run_id,
                it + 1,
                mean_reward=0.1 * it,
                mean_episode_length=100.0 + it,
                steps_per_s=1000.0,
                iteration_time_s=1.0,
                reward_curriculum=1.0,
                terrain_difficulty=0.01 * it,
                terms={"track_lin_vel": 0.5 + 0.01 * it, "action_rate": -0.1},
                extra={"action_std": 0.5 - 0.01 * it} if contact == "rigid" else None,
            )
        for scenario, n in (("slow", 2), ("fast", 1)):
            for index in range(n):
                fell = (contact, scenario, index) == GAIT_FELL
                n_steps = 300 if fell else GAIT_STEPS
                joints, feet = gait_arrays(contact, n_steps)
                row = {
                    "run_id": run_id,
                    "scenario": scenario,
                    "index": index,
                    "eval_seed": 1000,
                    "dt_s": GAIT_DT_S,
                    "duration_s": n_steps * GAIT_DT_S,
                    "distance_m": 2.0 + index,
                    "total_energy_j": 50.0 + 10 * index + (5 if contact == "soft" else 0),
                    "mech_energy_j": 10.0,
                    "mcot": 0.4 + 0.05 * index,
                    "tracking_error": 0.1,
                    "net_tracking_error": 0.05,
                    "fell": fell,
                    "diverged": False,
                }
                store_rollout(engine, row, joints, feet)
    return engine


@pytest.fixture
def gait_db(tmp_path):
    url = f"sqlite:///{tmp_path / 'gait.db'}"
    engine = build_gait_db(url)
    yield url, engine
    engine.dispose()


@pytest.fixture
def pg_gait_db(pg_url):
    engine = build_gait_db(pg_url)
    yield pg_url, engine
    engine.dispose()
