"""Physics settings that depart from the report's (``physics`` presets) walk a scripted trot
as the report's settings do, within stated tolerances; feet-only collisions are the same
simulation while an episode runs.

The scripted gait: a 1.5 Hz trot (diagonal legs in phase), each leg sweeping its hip yaw
so that the stance feet push the base along +x, lifting thigh and knee in swing; held for
5 s it walks about 1 m with no episode ending.

Tolerances, against what the study reads (the published rigid-vs-soft comparison):
- mean |joint torque| within 2 % and mean mechanical power (robot total of max(tau qdot, 0))
  within 3 %: the smallest differences the comparison reports between the contact models
  are 14 % in torque and 11 % in mechanical power, so a physics change inside these bounds
  moves each figure by at most a fifth of the smallest effect read from it;
- base path (x, y) within 1 cm of the report settings' path at every control step over the
  5 s: 1 % of the distance walked, below the 2.4 % spread of the published slow traversals'
  distance. The path is compared at sliding friction 0.8 and 1.0, where on the Perlin
  terrain a 1 um shift of the start moves the 5 s path by at most 4 mm (measured), so 1 cm
  measures the setting rather than the gait's sensitivity; at 0.3 and 0.5 the same shift
  moves it by up to 18 mm, a sliding foot amplifying any difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import pytest
import torch

from lunarexp.envs import make_env

from .conftest import env_cfg

TROT_HZ = 1.5
LEG_PHASE_RAD = np.array([0.0, math.pi, 0.0, math.pi])  # fl, rl, rr, fr: fl+rr, rl+fr
# Hip yaw moves a foot along the leg's tangent (-sin phi, cos phi); its x part is negative
# for fl (45 deg) and rl (135 deg), positive for rr and fr, so these signs make every stance
# foot move along -x relative to the base, which pushes the base along +x.
YAW_SIGN = np.array([1.0, 1.0, -1.0, -1.0])
START_XY_M = np.array([[0.0, 0.0], [3.0, 0.0]])
START_YAW_RAD = np.array([0.0, 1.0])
FRICTION = np.array([0.8, 1.0])
PERLIN_DIFFICULTY = 0.3  # the evaluation's gently sloped terrain


def scripted_trot(t_s: float, num_envs: int) -> torch.Tensor:
    """Actions (num_envs, 12) at time t_s: yaw 0.8 cos(theta), in swing (sin theta > 0)
    pitch +1.0 sin(theta) and knee -0.5 sin(theta), theta = 2 pi 1.5 Hz t + leg phase
    (x action_scale 0.3 rad)."""
    theta = 2 * math.pi * TROT_HZ * t_s + LEG_PHASE_RAD
    lift = np.maximum(np.sin(theta), 0.0)
    a = np.zeros((num_envs, 12))
    a[:, 0::3] = YAW_SIGN * 0.8 * np.cos(theta)
    a[:, 1::3] = 1.0 * lift
    a[:, 2::3] = -0.5 * lift
    return torch.as_tensor(a, dtype=torch.float32)


@dataclass
class Trot:
    qpos: np.ndarray  # (T, N, nq) at the end of each control step
    torque_abs_mean_nm: np.ndarray  # (N,) over joints, physics substeps and time
    power_mech_w: np.ndarray  # (N,) robot total (sum over joints), mean over time


def walk(terrain: str, *overrides: str, contact: str = "rigid", seconds: float = 5.0) -> Trot:
    """The scripted trot from fixed start poses; fails if any episode ends."""
    cfg = env_cfg(f"contact={contact}", f"terrain={terrain}", *overrides)
    n = len(START_XY_M)
    env = make_env(
        cfg, num_envs=n, seed=0, terrain_difficulty=PERLIN_DIFFICULTY if terrain != "flat" else None
    )
    env.max_episode_length = 10**6
    env.set_start_poses(START_XY_M, START_YAW_RAD)
    if contact == "rigid":
        env.set_friction(FRICTION)
    env.reset()
    env.measure_physics_rate = True
    qpos, torque, power = [], [], []
    for k in range(int(round(seconds * cfg.env.control_hz))):
        _, _, done, _ = env.step(scripted_trot(k * env.control_dt, n))
        assert not done.any(), f"an episode ended at step {k + 1}: the check needs a running gait"
        qpos.append(env.qpos.copy())
        means = env.joint_interval.means()
        torque.append(means["torque_abs_mean_nm"].mean(axis=1))
        power.append(means["power_mech_w"].sum(axis=1))
    return Trot(np.array(qpos), np.mean(torque, axis=0), np.mean(power, axis=0))


@pytest.mark.parametrize("terrain", ["flat", "perlin_gentle"])
def test_the_fast_physics_preset_walks_the_scripted_trot_as_the_report_settings_do(terrain):
    report = walk(terrain, "physics=report")
    fast = walk(terrain, "physics=fast")
    walked_m = np.linalg.norm(report.qpos[-1, :, :2] - report.qpos[0, :, :2], axis=-1)
    assert (walked_m > 0.5).all()  # the gait walks: the path check is not of a robot standing
    path_error_m = np.linalg.norm(fast.qpos[..., :2] - report.qpos[..., :2], axis=-1).max(axis=0)
    assert (path_error_m <= 0.01).all(), path_error_m
    np.testing.assert_allclose(fast.torque_abs_mean_nm, report.torque_abs_mean_nm, rtol=0.02)
    np.testing.assert_allclose(fast.power_mech_w, report.power_mech_w, rtol=0.03)


@pytest.mark.parametrize(
    "contact,terrain,seconds",
    [("rigid", "flat", 5.0), ("rigid", "perlin_gentle", 5.0), ("soft", "flat", 2.0)],
)
def test_feet_only_collisions_are_the_same_simulation_while_the_episode_runs(
    contact, terrain, seconds
):
    # While no base, thigh or shank geom is at or below the surface (else the episode ends)
    # those geoms have no contacts, so MuJoCo resolves the same foot contacts in the same
    # order: the same computation, step for step.
    every = walk(terrain, "physics.collide=all", contact=contact, seconds=seconds)
    feet = walk(terrain, "physics.collide=feet", contact=contact, seconds=seconds)
    np.testing.assert_array_equal(feet.qpos, every.qpos)
    np.testing.assert_array_equal(feet.torque_abs_mean_nm, every.torque_abs_mean_nm)


DROP_M = 0.10  # base bottom above its surface at release
RAISED_Q = np.array([0.0, 1.2, -0.4])  # legs raised above the base: the base lands first


def termination_step(contact: str, collide: str, steps: int = 30) -> int | None:
    """Control step (1-based) at which a robot released level, base bottom DROP_M above the
    surface it stands on and legs held raised, ends its episode."""
    env = make_env(
        env_cfg(f"contact={contact}", "terrain=flat", f"physics.collide={collide}"),
        num_envs=1,
        seed=0,
    )
    env.max_episode_length = 10**6
    env.set_start_poses(np.zeros((1, 2)), np.zeros(1))
    env.reset()
    q = np.tile(RAISED_Q, 4)
    env.qpos[0, 2] = env.soil_offset_m + 0.5 * float(env.cfg.robot.base_size_m[2]) + DROP_M
    env.qpos[0, env.info.qpos_joints] = q
    env.ctrl[0] = q
    env.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
    action = torch.as_tensor(
        (q - env.info.default_q) / float(env.cfg.env.action_scale), dtype=torch.float32
    )[None]
    for t in range(1, steps + 1):
        _, _, done, extras = env.step(action)
        if bool(done[0]):
            assert not bool(extras["time_outs"][0])
            return t
    return None


@pytest.mark.parametrize("contact", ["rigid", "soft"])
def test_without_body_collisions_a_dropped_base_ends_its_episode_at_the_derived_step(contact):
    # Free fall in lunar gravity brings the base bottom to the surface after
    # sqrt(2 x 0.10 / 1.62) = 0.351 s, inside control step 18 (0.34 .. 0.36 s). Without a
    # base collision nothing holds the box up, so at that step's end it is below the surface
    # and the geometric rule ends the episode; with it, MuJoCo's soft contact (20 ms time
    # constant) still lets the box penetrate at that step's end, one step of slack.
    expected = math.ceil(math.sqrt(2 * DROP_M / 1.62) / 0.02)
    assert expected == 18
    assert termination_step(contact, "feet") == expected
    assert abs(termination_step(contact, "all") - expected) <= 1
