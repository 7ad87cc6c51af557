"""The ``physics`` config reaches the compiled model: solver options and collision flags;
the report's preset is MuJoCo's defaults and ``paper`` keeps it."""

from __future__ import annotations

import mujoco
import pytest

from lunarexp.config import ConfigError, compose
from lunarexp.robot.model import FOOT_NAMES, UNDESIRED_CONTACT_BODIES, build_model, robot_info


def model_of(*overrides: str) -> tuple[mujoco.MjModel, object]:
    cfg = compose(list(overrides))
    model, info = build_model(
        cfg.robot, cfg.contact.physics_hz, cfg.env.gravity_m_s2, physics=cfg.physics
    )
    return model, info


def test_the_report_physics_preset_is_mujocos_default_options():
    # The report ran MuJoCo's defaults; an empty spec compiles with exactly those.
    default = mujoco.MjSpec().compile().opt
    model, _ = model_of("physics=report")
    for key in ("solver", "iterations", "ls_iterations", "cone"):
        assert getattr(model.opt, key) == getattr(default, key), key
    assert model.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL


def test_solver_settings_are_written_to_the_model_options():
    model, _ = model_of(
        "physics.solver=pgs",
        "physics.iterations=10",
        "physics.ls_iterations=7",
        "physics.cone=elliptic",
    )
    assert model.opt.solver == mujoco.mjtSolver.mjSOL_PGS
    assert (model.opt.iterations, model.opt.ls_iterations) == (10, 7)
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC


def test_feet_only_collisions_leave_the_base_thigh_and_shank_geoms_out():
    every, info = model_of("physics.collide=all")
    feet, _ = model_of("physics.collide=feet")
    bodies = info.undesired_geoms
    assert len(bodies) == len(UNDESIRED_CONTACT_BODIES)
    assert (every.geom_contype[bodies] == 1).all() and (feet.geom_contype[bodies] == 0).all()
    assert (feet.geom_conaffinity[bodies] == 0).all()
    foot_geoms = [feet.geom(name).id for name in FOOT_NAMES]
    assert (feet.geom_contype[foot_geoms] == 1).all()
    # The geoms stay (with their masses): the termination rule probes them.
    assert robot_info(feet, compose([]).robot).total_mass_kg == pytest.approx(
        robot_info(every, compose([]).robot).total_mass_kg, abs=1e-12
    )


def test_paper_keeps_the_report_physics_and_quick_selects_the_fast_preset():
    assert compose(["scale=paper"]).physics.name == "report"
    assert compose(["scale=smoke"]).physics.name == "report"
    quick = compose(["scale=quick"])
    assert quick.physics.name == "fast"
    assert compose(["scale=quick", "physics=report"]).physics.name == "report"


@pytest.mark.parametrize("key", ["physics.iterations", "physics.ls_iterations"])
def test_solver_iteration_counts_below_one_are_refused_naming_the_key(key):
    with pytest.raises(ConfigError, match=key):
        compose([f"{key}=0"])
