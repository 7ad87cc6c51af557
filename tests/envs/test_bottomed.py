"""A foot that goes through the soil layer onto the rigid ground under it is flagged.

By hand (docs/rft.md, "The soil presets' values"): at zeta = 2.08e5 N/m^3 a 3 cm
hemisphere with its lowest point D deep carries
F(D) = zeta 2 pi R^2 int (D - R (1 - cos b)) alpha_z(b) sin b db, 1.56 N at D = 10 mm,
below the 5.47 N a standing foot carries: in a 10 mm layer every standing foot rests on
the ground beneath. It carries 5.47 N at 20.6 mm, far above a 0.12 m layer's bottom.
"""

from __future__ import annotations

import torch

from lunarexp.envs import make_env

from .conftest import env_cfg


def stand(*overrides: str, steps: int = 50):
    env = make_env(env_cfg("terrain=flat", *overrides), num_envs=2, seed=0)
    flags = []
    for _ in range(steps):
        env.step(torch.zeros(env.num_envs, env.num_actions))
        flags.append(env.foot_bottomed.copy())
    return env, flags


def test_a_foot_pressed_through_a_thin_layer_is_bottomed():
    env, flags = stand("contact=soft", "contact.soil_depth_m=0.01")
    assert flags[-1].all()
    assert (env.foot_sinkage_m >= 0.01 - 1e-3).all()  # down to the layer's bottom


def test_a_foot_resting_in_a_deep_layer_is_not_bottomed():
    env, flags = stand("contact=soft", "contact.soil_depth_m=0.12")
    assert not any(f.any() for f in flags)
    assert (env.foot_sinkage_m < 0.06).all()  # far above the bottom (~20 mm at rest)


def test_rigid_feet_are_never_bottomed():
    _, flags = stand("contact=rigid", steps=10)
    assert not any(f.any() for f in flags)
