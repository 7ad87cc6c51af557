"""Physics-rate joint power (``measure_physics_rate``) against an integration done here.

The reference steps a plain ``mujoco.MjData`` (the batch's own model and state of env 0) at
the physics rate under the same scripted trot and, for soft soil, the same RFT wrenches,
and takes each substep's joint power as the work the torque did over the angle the joint
swept, tau_k (q_{k+1} - q_k) / dt, so it reads no velocity at all. Averaged over each
control step it must match the environment's interval means; the step-end reading the
report used misses most of a 1.5 Hz gait's power.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from lunarexp.analysis.power import JOINT_MEAN_COLUMNS
from lunarexp.contact.soft import RFTContact
from lunarexp.envs import make_env
from lunarexp.robot.model import LEGS

from .conftest import env_cfg

GAIT_HZ = 1.5
STEPS = 40  # 0.8 s: more than a gait period (0.67 s)
SETTLE_STEPS = 15


def trot_actions(t_s: float, amplitude: float = 1.0) -> np.ndarray:
    """(12,) actions: diagonal legs in phase, hip pitch and knee a quarter period apart
    (0.3 rad joint amplitude at the env's action scale), hip yaw still."""
    phase = {"fl": 0.0, "rr": 0.0, "rl": math.pi, "fr": math.pi}
    out = []
    for leg in LEGS:
        w = 2 * math.pi * GAIT_HZ * t_s + phase[leg]
        out += [0.0, amplitude * math.sin(w), amplitude * math.cos(w)]
    return np.array(out)


def step_env(env, t: int) -> None:
    a = trot_actions(t * env.control_dt) if t >= SETTLE_STEPS else np.zeros(12)
    env.step(torch.as_tensor(np.tile(a, (env.num_envs, 1)), dtype=torch.float32))


class Reference:
    """Env 0 of ``env`` re-simulated on a plain MjData, one mj_step at a time."""

    def __init__(self, env):
        self.env = env
        self.m = env.batch.get_model(0)
        self.d = env.batch.get_data(0)
        self.rft = RFTContact(env.cfg.contact, env.cfg.robot, 1) if env.contact.granular else None

    def control_step(self, t: int) -> dict[str, np.ndarray]:
        env, m, d, info = self.env, self.m, self.d, self.env.info
        a = trot_actions(t * env.control_dt) if t >= SETTLE_STEPS else np.zeros(12)
        d.ctrl[:] = env.cfg.env.action_scale * a + info.default_q
        dt = m.opt.timestep
        power, torque = [], []
        for _ in range(env.substeps):
            if self.rft is not None:
                self._apply_rft()
            q_before = d.qpos[info.qpos_joints].copy()
            mujoco.mj_step(m, d)
            tau = d.actuator_force.copy()  # the torque mj_step applied over this substep
            power.append(tau * (d.qpos[info.qpos_joints] - q_before) / dt)
            torque.append(tau)
            if self.rft is not None:  # sensors at the new state, for the next wrench
                mujoco.mj_fwdPosition(m, d)
                mujoco.mj_sensorPos(m, d)
                mujoco.mj_fwdVelocity(m, d)
                mujoco.mj_sensorVel(m, d)
        power, torque = np.array(power), np.array(torque)
        return {
            "power_mech_w": np.maximum(power, 0.0).mean(0),
            "power_net_w": power.mean(0),
            "torque_abs_mean_nm": np.abs(torque).mean(0),
            "torque_sq_mean_nm2": (torque**2).mean(0),
            "torque_abs_max_nm": np.abs(torque).max(0),
        }

    def _apply_rft(self) -> None:
        env, d, info = self.env, self.d, self.env.info
        pos = d.site_xpos[info.foot_sites][None]
        rot = d.site_xmat[info.foot_sites].reshape(1, 4, 3, 3)
        linvel = d.sensordata[info.sensor_foot_linvel][None]
        angvel = d.sensordata[info.sensor_foot_angvel][None]
        ground_z, ground_n = env.terrain.height_and_normal(pos[..., 0], pos[..., 1], env.difficulty)
        wrench, _ = self.rft.wrenches(
            pos, rot, linvel, angvel, ground_z, ground_n, env.contact.zeta[:1]
        )
        d.xfrc_applied[info.foot_bodies] = wrench[0]


@pytest.mark.parametrize("contact", ["rigid", "soft"])
def test_interval_means_match_a_substep_integration_of_a_scripted_trot(contact):
    env = make_env(env_cfg(f"contact={contact}", "terrain=flat"), num_envs=2, seed=3)
    env.measure_physics_rate = True
    ref = Reference(env)
    got = {k: [] for k in JOINT_MEAN_COLUMNS}
    want = {k: [] for k in JOINT_MEAN_COLUMNS}
    step_end_mech = []
    for t in range(SETTLE_STEPS + STEPS):
        step_env(env, t)
        expected = ref.control_step(t)
        if t < SETTLE_STEPS:
            continue
        means = env.joint_interval.means()
        for k in JOINT_MEAN_COLUMNS:
            got[k].append(means[k][0])
            want[k].append(expected[k])
        snap = env.last_snapshot
        step_end_mech.append(np.maximum(snap.torque_nm[0] * snap.qdot[0], 0.0))
    # The plain MjData follows the batch to ~1e-9 rad, not bit for bit (contact solver
    # warm starts), hence 1e-4 relative / 1e-4 W or N m absolute (the means are ~1 W, 1 N m).
    for k in JOINT_MEAN_COLUMNS:
        np.testing.assert_allclose(
            np.array(got[k]), np.array(want[k]), rtol=1e-4, atol=1e-4, err_msg=k
        )
    mean_mech_w = 12 * np.mean(want["power_mech_w"])  # per robot
    assert mean_mech_w > 1.0, "the scripted trot does work"
    # The report's reading: one sample per 20 ms step of a 1.5 Hz gait misses the power
    # between samples (measured here -40 % rigid and soft); the interval mean does not.
    assert 12 * np.mean(step_end_mech) < 0.8 * mean_mech_w


def test_measuring_at_the_physics_rate_leaves_the_trajectory_unchanged():
    cfg = env_cfg("contact=rigid", "terrain=flat")
    plain, measured = (make_env(cfg, num_envs=2, seed=3) for _ in range(2))
    measured.measure_physics_rate = True
    for t in range(SETTLE_STEPS + 10):
        step_env(plain, t)
        step_env(measured, t)
    np.testing.assert_array_equal(plain.qpos, measured.qpos)
    np.testing.assert_array_equal(plain.actuator_force, measured.actuator_force)
