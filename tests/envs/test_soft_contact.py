"""RFT contact at environment level: resting sinkage, time-step convergence, energy.

Resting depth, by hand: a sphere of radius R = 0.03 m whose lowest point is D below the soil
surface has its surface point at polar angle theta (from the bottom) at depth
d = D - R (1 - cos theta); the face there has attack angle beta = theta, and for a static
(vertical) intrusion Li's generic fit gives alpha_z(beta, pi/2) = A00 + B01 + (A10 + B11 +
B-11) cos 2 beta = 0.564 + 0.436 cos 2 beta (docs/conventions.md, "Zeta units"). The
vertical force is
F(D) = zeta 2 pi R^2 int_0^theta_max d(theta) alpha_z(theta) sin(theta) dtheta,
cos theta_max = 1 - D / R, and the foot rests where F(D) = 13.5 x 1.62 / 4 = 5.47 N.

That static depth is the shallowest a resting foot can be. The soil is rigid-plastic
(lunarexp.contact.rest): a landing foot sinks with F(D) against it and is not pushed back,
so it rests deeper, at most where the soil's work int_0^D F has taken all the energy its
share of the robot released, W / 4 x (fall + D) (see plastic_landing_depth_m).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch

from lunarexp.config import compose
from lunarexp.envs import make_env

from .conftest import env_cfg

R = 0.03
LOAD_N = 13.5 * 1.62 / 4
SOIL_M = 0.12  # soil_depth_m of conf/contact/soft.yaml


def cap_force_n(depth_m: float, zeta: float) -> float:
    theta_max = math.acos(1.0 - min(depth_m, R) / R)
    theta = np.linspace(0.0, theta_max, 20001)
    integrand = (
        (depth_m - R * (1 - np.cos(theta))) * (0.564 + 0.436 * np.cos(2 * theta)) * np.sin(theta)
    )
    return zeta * 2 * math.pi * R**2 * np.trapezoid(integrand, theta)


def resting_depth_m(zeta: float, load_n: float = LOAD_N) -> float:
    lo, hi = 0.0, R
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cap_force_n(mid, zeta) < load_n else (lo, mid)
    return 0.5 * (lo + hi)


def plastic_landing_depth_m(zeta: float, fall_m: float, load_n: float = LOAD_N) -> float:
    """Deepest rest of a foot carrying load_n whose body fell fall_m (to the surface, plus
    the legs' sag under load) onto the soil: where int_0^D F(x) dx = load_n (fall_m + D)
    (bisection; the left side grows faster past the static depth). An upper bound: joint
    springs and damping take some of that energy too."""

    def excess_j(depth_m: float) -> float:
        x = np.linspace(0.0, depth_m, 801)
        return np.trapezoid([cap_force_n(xi, zeta) for xi in x], x) - load_n * (fall_m + depth_m)

    lo, hi = resting_depth_m(zeta, load_n), 0.2
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess_j(mid) < 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


def test_cap_integral_reproduces_the_derived_static_depths():
    # docs/conventions.md, "Zeta units": ~20 mm at 2.1e5 and ~1.7 mm at 2.15e7 for 5.5 N on a
    # 3 cm foot.
    assert resting_depth_m(2.08e5) == pytest.approx(0.020, rel=0.05)
    assert resting_depth_m(2.15e7) == pytest.approx(0.0017, rel=0.05)


def stand(overrides=(), seconds=2.0, n=2, deepest=None):
    env = make_env(env_cfg("contact=soft", "terrain=flat", *overrides), num_envs=n, seed=0)
    for _ in range(int(round(seconds * 50))):
        _, _, done, _ = env.step(torch.zeros(n, 12))
        assert not done.any()
        if deepest is not None:
            np.maximum(deepest, env.foot_sinkage_m, out=deepest)
    # Depth of each sphere's lowest point below the soil surface (z = SOIL_M on flat ground).
    foot_z = env.foot_positions_w()[..., 2]
    return env, SOIL_M - (foot_z - R)


def test_standing_robot_rests_between_the_static_and_the_plastic_depth():
    # Spawned 5 mm above the soil; the legs' PD joints sag 11.1 mm under the load
    # (test_standing), so each foot's share of the robot falls at most 16.1 mm plus its
    # sinkage: 20.4 mm <= sinkage <= 46.2 mm.
    deepest = np.zeros((2, 4))
    env, sink = stand(seconds=2.5, deepest=deepest)
    static = resting_depth_m(2.08e5)
    assert (sink > 0.98 * static).all()  # 2 %: the mesh's area deficit and quadrature
    assert (sink < plastic_landing_depth_m(2.08e5, 0.005 + 0.0111)).all()
    # Not pushed back: at rest each foot is within its stick spring's unloading, F / k (the
    # deepest force, at most F(D)), of the deepest it went.
    k = env.cfg.contact.stick_stiffness_n_m
    unload_m = np.array([[cap_force_n(d, 2.08e5) / k for d in row] for row in deepest])
    assert (env.foot_sinkage_m >= deepest - unload_m - 1e-6).all()
    # The env's own sinkage (deepest face centroid) says the same within the mesh's facet size.
    np.testing.assert_allclose(env.foot_sinkage_m, sink, atol=1e-3)
    # And the soil carries the weight: mean vertical RFT force per foot = W / 4.
    np.testing.assert_allclose(env.foot_normal_force_n, LOAD_N, rtol=0.05)


def test_sinkage_and_height_converge_in_the_physics_rate():
    env800, sink800 = stand(["contact.physics_hz=800"], seconds=1.0)
    env1600, sink1600 = stand(["contact.physics_hz=1600"], seconds=1.0)
    np.testing.assert_allclose(sink1600, sink800, rtol=0.03)
    np.testing.assert_allclose(env1600.base_pos_w[:, 2], env800.base_pos_w[:, 2], rtol=0.03)


def _energy_j(env, i):
    model, data = env.batch.get_model(i), env.batch.get_data(i)
    mujoco.mj_forward(model, data)
    mujoco.mj_energyPos(model, data)  # gravity (per-simulation vector) and springs (none)
    mujoco.mj_energyVel(model, data)
    return data.energy[0] + data.energy[1]


@pytest.mark.parametrize("contact", ["soft", "rigid"])
def test_passive_robot_dropped_on_flat_and_20_degree_slope_never_gains_energy(contact):
    """Passive robot (kp ~ 0, kd = 0; joint damping stays, it only dissipates) dropped from 5 cm.

    The slope is gravity tilted by 20 degrees about y in env 1, through the Batch's
    per-simulation option (``expand("opt.gravity")``): the soil plane stays z = 0, so
    the terrain query, the soil normal and the RFT frames are unchanged, and the physics is
    that of a 20-degree slope in a rotated world. (RFT's overburden factor |n_soil . e_z|
    stays 1 instead of cos 20 = 0.94: a slightly stiffer soil, irrelevant to energy.)
    The physics substeps are driven directly (``_physics_step``), as the collapsing robot
    would otherwise be terminated and reset by ``step``.
    """
    env = make_env(
        env_cfg(
            f"contact={contact}", "terrain=flat", "robot.kp_nm_rad=1e-9", "robot.kd_nm_s_rad=0"
        ),
        num_envs=2,
        seed=0,
    )
    tilt = math.radians(20.0)
    env.batch.expand("opt.gravity")[1] = [1.62 * math.sin(tilt), 0.0, -1.62 * math.cos(tilt)]
    env.qpos[:, 2] += 0.045  # spawn is 5 mm above the surface: drop from 5 cm
    env.qvel[:] = 0.0
    env.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)

    rft_work_j = np.zeros(2)
    dt = env.model.opt.timestep
    if env.contact.granular:
        kernel = env.contact.wrenches

        def work_recording(pos, rot, linvel, angvel, ground_z, ground_n, zeta):
            nonlocal rft_work_j
            wrench, depth = kernel(pos, rot, linvel, angvel, ground_z, ground_n, zeta)
            power = np.einsum("nki,nki->n", wrench[..., :3], linvel) + np.einsum(
                "nki,nki->n", wrench[..., 3:], angvel
            )
            rft_work_j = rft_work_j + power * dt
            assert (rft_work_j <= 1e-3).all(), "the soil returned more work than it absorbed"
            return wrench, depth

        env.contact.wrenches = work_recording

    e0 = np.array([_energy_j(env, i) for i in range(2)])
    energies = []
    for _ in range(75):  # 1.5 s: fall, impact, collapse, rest
        env._physics_step()
        energies.append([_energy_j(env, i) for i in range(2)])
    energies = np.array(energies)
    assert np.isfinite(energies).all()
    # Tolerance 1 mJ = 0.1 % of the drop's m g h = 13.5 x 1.62 x 0.05 = 1.09 J.
    assert (energies <= e0 + 1e-3).all(), (energies - e0).max(axis=0)
    # It did land and dissipate (at least the drop's potential energy, 1.09 J).
    assert (energies[-1] < e0 - 1.0).all()
    if env.contact.granular:
        assert (rft_work_j < 0).all()  # the soil absorbed energy


def test_environment_applies_the_single_foot_wrench():
    # The env's batched path (foot gather, terrain query, soil offset, kernel, xfrc rows) must
    # give each foot what wrench_on_flat_ground gives that foot alone on flat soil whose
    # surface lies soil_depth_m above the fallback ground (z = 0).
    from lunarexp.contact.rft import wrench_on_flat_ground

    # v_static = 0: no rest state, so every foot gets the kernel's wrench for its motion.
    env = make_env(
        env_cfg("contact=soft", "terrain=flat", "contact.v_static_m_s=0"), num_envs=3, seed=4
    )
    rng = np.random.default_rng(0)
    for _ in range(6):  # walk the joints about so the feet move, tilt and sink unevenly
        env.step(torch.as_tensor(rng.uniform(-1, 1, (3, env.num_actions)), dtype=torch.float32))
    calls = []
    kernel = env.contact.wrenches

    def recording(pos, rot, linvel, angvel, *rest):
        wrench, depth = kernel(pos, rot, linvel, angvel, *rest)
        calls.append([a.copy() for a in (pos, rot, linvel, angvel, wrench)])
        return wrench, depth

    env.contact.wrenches = recording
    env.step(torch.zeros(3, env.num_actions))
    pos, rot, linvel, angvel, wrench = calls[-1]
    np.testing.assert_array_equal(env.xfrc[:, env.info.foot_bodies], wrench)  # last substep's
    assert np.count_nonzero(wrench[..., 2]) >= 6
    quat = np.zeros(4)
    for i in range(3):
        for k in range(4):
            mujoco.mju_mat2Quat(quat, rot[i, k].ravel())
            force, torque = wrench_on_flat_ground(
                env.contact.mesh,
                pos[i, k],
                quat,
                linvel[i, k],
                angvel[i, k],
                env.contact.zeta[i],
                soil_surface_z=SOIL_M,
                params=env.contact.params,
            )
            scale = max(np.linalg.norm(force), 1e-9)
            np.testing.assert_allclose(wrench[i, k, :3], force, atol=5e-5 * scale)
            np.testing.assert_allclose(wrench[i, k, 3:], torque, atol=5e-5 * scale * R)


@pytest.mark.parametrize("threads", [1, 2, 0])
def test_the_soil_kernel_runs_on_the_configured_simulation_threads(threads):
    # runtime.sim_threads bounds numba's threads for the RFT kernel as it bounds MuJoCo's
    # (0: every thread numba has). The fixture above has set numba to 1 thread.
    import numba

    env = make_env(
        compose([f"runtime.sim_threads={threads}", "contact=soft", "terrain=flat"]),
        num_envs=2,
        seed=0,
    )
    env.step(torch.zeros(2, 12))
    available = numba.config.NUMBA_NUM_THREADS
    assert numba.get_num_threads() == (min(threads, available) if threads else available)
