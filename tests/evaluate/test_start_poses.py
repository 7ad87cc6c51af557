"""Evaluation traversals: every commanded path stays on the evenly rough terrain, rigid and
soft traversals of the same index are paired, and rigid feet slide at one stated friction."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from sqlalchemy import select
from sqlalchemy.orm import Session

from lunarexp.config import compose
from lunarexp.db import Rollout, RunRegistry, open_db
from lunarexp.envs.quadruped_env import TERRAIN_TILES
from lunarexp.evaluate.driver import eval_config, scenario_draws, scenario_steps, setup_scenario
from lunarexp.evaluate.start_poses import EDGE_MARGIN_M, commanded_path_xy
from lunarexp.evaluate.traversals import evaluate_run
from lunarexp.terrain import Terrain

SCALES = sorted(p.stem for p in (Path(__file__).parents[2] / "conf" / "scale").glob("*.yaml"))


def euler_path(commands, duration_s, start_xy, start_yaw, dt_s=1e-3):
    """The base path integrated step by step from the base-frame command: heading
    psi += w dt, position += R(psi) (vx, vy) dt at the step's mid heading. (N, K, 2)."""
    steps = int(round(duration_s / dt_s))
    xy = np.array(start_xy, float)
    path = [xy.copy()]
    for k in range(steps):
        psi = start_yaw + commands[:, 2] * (k + 0.5) * dt_s
        c, s = np.cos(psi), np.sin(psi)
        xy += dt_s * np.stack(
            [c * commands[:, 0] - s * commands[:, 1], s * commands[:, 0] + c * commands[:, 1]],
            axis=-1,
        )
        path.append(xy.copy())
    return np.stack(path, axis=1)


def test_commanded_path_is_the_integrated_body_frame_command():
    commands = np.array([[0.2, 0.1, 0.05], [0.4, -0.2, 0.0], [0.2, 0.0, -0.05], [0.4, 0.2, 1e-9]])
    start = np.array([[1.0, 2.0], [0.0, 0.0], [3.0, -1.0], [-2.0, 5.0]])
    yaw = np.array([0.5, -1.0, 2.0, 3.0])
    analytic = commanded_path_xy(commands, 25.0, start, yaw, samples=26)
    fine = euler_path(commands, 25.0, start, yaw)[:, ::1000]
    np.testing.assert_allclose(analytic, fine, atol=1e-6)
    # A pure turn: radius |v| / |w| = 4 m, a quarter circle in 10 pi s ends 4 m ahead, 4 m left.
    quarter = commanded_path_xy(
        np.array([[0.2, 0.0, 0.05]]), 10 * math.pi, np.zeros((1, 2)), np.zeros(1), samples=2
    )
    np.testing.assert_allclose(quarter[0, -1], [4.0, 4.0], atol=1e-12)


@pytest.mark.parametrize("scale", SCALES)
def test_every_evaluation_path_stays_a_metre_inside_the_evenly_rough_terrain(scale):
    # At every scale preset (paper: 100 traversals per scenario) and several run seeds, each
    # path, integrated step by step from its start pose, stays EDGE_MARGIN_M inside the part
    # of the evaluation terrain that the edge fade leaves at the one evaluation amplitude.
    cfg = compose([f"scale={scale}"])
    ecfg = eval_config(cfg)
    assert ecfg.terrain.uniform_amplitude
    terrain = Terrain.from_config(ecfg.terrain, seed=0, rows=TERRAIN_TILES, cols=TERRAIN_TILES)
    # 24 m field, 6 m tiles: edge band 0.5 m flat + 2 m fade, interior |x|, |y| <= 9.5 m.
    assert terrain.interior_half_m == pytest.approx(9.5)
    n = int(cfg.scale.eval_traversals)
    for seed in (0, 1, 17):
        for k, scenario in enumerate(cfg.eval.scenarios):
            eval_seed = seed + int(cfg.eval.seed_offset) + 7919 * k
            commands, xy, yaw = scenario_draws(cfg, scenario, n, eval_seed, terrain.interior_half_m)
            assert commands.shape == (n, 3) and xy.shape == (n, 2) and yaw.shape == (n,)
            duration_s = scenario_steps(cfg, scenario) / float(cfg.env.control_hz)
            path = euler_path(commands, duration_s, xy, yaw, dt_s=0.01)
            reach_m = np.abs(path).max(axis=(1, 2))
            assert (reach_m <= terrain.interior_half_m - EDGE_MARGIN_M + 1e-4).all()


def test_rigid_and_soft_traversals_with_the_same_index_start_alike():
    scenario_of = {}
    envs = {}
    for contact in ("rigid", "soft"):
        cfg = compose(["runtime.sim_threads=1", f"contact={contact}"])
        sc = setup_scenario(cfg, cfg.eval.scenarios[0], 3, seed=1005)
        envs[contact] = sc.env, sc.commands
        scenario_of[contact] = cfg
    (rigid, r_cmd), (soft, s_cmd) = envs["rigid"], envs["soft"]
    np.testing.assert_array_equal(r_cmd, s_cmd)
    np.testing.assert_array_equal(rigid.start_xy_m, soft.start_xy_m)
    np.testing.assert_array_equal(rigid.start_yaw_rad, soft.start_yaw_rad)
    np.testing.assert_array_equal(rigid.terrain.heights_m(0.3), soft.terrain.heights_m(0.3))
    for env in (rigid, soft):
        np.testing.assert_allclose(env.base_pos_w[:, :2], env.start_xy_m, atol=1e-12)
        # Heading of the base x axis in the world, from the reset quaternion.
        yaw = np.arctan2(env.base_rot[:, 1, 0], env.base_rot[:, 0, 0])
        np.testing.assert_allclose(yaw, env.start_yaw_rad, atol=1e-12)
        # Spawned 5 mm above the surface it stands on (soil surface 5 cm up in soft).
        ground_z, _ = env.ground_under(env.start_xy_m)
        np.testing.assert_allclose(
            env.base_pos_w[:, 2] - ground_z - env.soil_offset_m,
            env.info.stand_height_m + 0.005,
            atol=1e-12,
        )
    # Rigid feet slide at eval.friction = 0.3, as soft's ground under the soil does.
    np.testing.assert_array_equal(rigid.friction, 0.3)
    np.testing.assert_array_equal(soft.friction, 0.3)
    fr = rigid.batch.expand("geom_friction")
    np.testing.assert_array_equal(fr[:, rigid.info.foot_geoms, 0], 0.3)


def test_randomised_evaluation_friction_is_drawn_from_the_evaluation_seed():
    cfg = compose(["runtime.sim_threads=1", "contact=rigid", "eval.friction=null"])
    a = setup_scenario(cfg, cfg.eval.scenarios[0], 8, seed=1005).env.friction
    b = setup_scenario(cfg, cfg.eval.scenarios[0], 8, seed=1005).env.friction
    np.testing.assert_array_equal(a, b)
    assert np.unique(a).size == 8 and a.min() >= 0.1 and a.max() <= 1.1  # report's ranges


def test_rollouts_hold_each_traversals_start_pose_and_friction(tmp_path):
    cfg = compose(
        [
            "runtime.sim_threads=1",
            "contact=rigid",
            "scale.eval_traversals=2",
            "scale.eval_duration_scale=0.004",
            "eval.store_foot_samples=false",
        ]
    )
    engine = open_db(f"sqlite:///{tmp_path / 'lunarexp.db'}")
    run_id = (
        RunRegistry(engine)
        .resolve("a" * 64, {"name": "a"}, "rigid", 0, False, tmp_path / "art")
        .record.id
    )
    policy = lambda obs: torch.zeros(obs["policy"].shape[0], 12)  # noqa: E731
    evaluate_run(cfg, policy, engine, run_id, mass_kg=13.5, progress=False)
    with Session(engine) as session:
        rows = session.scalars(select(Rollout)).all()
    assert len(rows) == 2 * len(cfg.eval.scenarios)
    for row in rows:
        k = [str(s.name) for s in cfg.eval.scenarios].index(row.scenario)
        _, xy, yaw = scenario_draws(cfg, cfg.eval.scenarios[k], 2, row.eval_seed, 9.5)
        i = row.traversal_index
        assert (row.start_x_m, row.start_y_m, row.start_yaw_rad) == (xy[i, 0], xy[i, 1], yaw[i])
        assert row.friction == 0.3
    engine.dispose()
