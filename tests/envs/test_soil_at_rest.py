"""The soil at rest holds a standing robot as rigid ground does: pushed sideways with 10 % of
its weight, the soft robot drifts no faster than twice the rigid one.

Each foot then carries a sideways 0.1 x W / 4 = 0.55 N; RFT's drag on a foot resting ~35 mm
deep is ~3 N (tests/contact/test_rft_mujoco.py), so the grains hold it (lunarexp.contact.rest)
and only the legs' PD joints give way, once. On rigid ground (friction 0.3 > 0.1) MuJoCo's
soft contact creeps slowly. The old rest regularisation (drag proportional to speed below
0.05 m/s) let the soft robot drift at 1.94 cm/s against the rigid 0.31 cm/s.
"""

from __future__ import annotations

import pytest
import torch

from lunarexp.envs import make_env

from .conftest import env_cfg

STAND_STEPS, PUSH_STEPS = 75, 150  # 1.5 s to settle, 3 s pushed (50 Hz control)
FRICTION_0_3 = (
    "contact.friction.static_range=[0.3,0.3]",
    "contact.friction.dynamic_factor_range=[1.0,1.0]",
)


def drift_m_s(contact: str, *overrides: str) -> float:
    """Mean base speed along the push over the push's last 1.5 s."""
    env = make_env(
        env_cfg(f"contact={contact}", "terrain=flat", *FRICTION_0_3, *overrides), num_envs=1, seed=0
    )
    zero = torch.zeros(1, env.num_actions)
    for _ in range(STAND_STEPS):
        env.step(zero)
    push_n = 0.1 * env.total_mass_kg * float(env.cfg.env.gravity_m_s2)
    x = []
    for _ in range(PUSH_STEPS):
        env.xfrc[:, env.info.base_body, 0] = push_n
        _, _, done, _ = env.step(zero)
        assert not done.any()
        x.append(env.base_pos_w[0, 0])
    half = PUSH_STEPS // 2
    return (x[-1] - x[half - 1]) / ((PUSH_STEPS - half) * env.control_dt)


@pytest.fixture(scope="module")
def rigid_drift_m_s():
    return drift_m_s("rigid")


def test_pushed_standing_robot_drifts_on_soil_within_twice_rigid(rigid_drift_m_s):
    soft = drift_m_s("soft")
    assert rigid_drift_m_s > 0.0
    assert abs(soft) <= 2.0 * rigid_drift_m_s
