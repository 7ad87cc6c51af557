"""A free hemisphere foot dropped on RFT soil in MuJoCo (lunar gravity, wrench through
xfrc_applied): resting depth, time-step convergence, no energy gain."""

import mujoco
import numpy as np
import pytest

from lunarexp.contact.foot_mesh import mesh_faces
from lunarexp.contact.rft import hemisphere_foot, rft_foot_wrenches

R = 0.03
G_MOON = 1.62
LOAD_N = 13.5 * G_MOON / 4  # a quarter of the robot's lunar weight, 5.47 N
MASS_KG = LOAD_N / G_MOON
INERTIA = 0.4 * MASS_KG * R**2  # hemisphere about its flat face's centre: 2/5 m R^2
FACES = mesh_faces(hemisphere_foot(R))


def sphere_cap_lift_n(zeta, depth):
    """Analytic lift of the dome pressed to depth d; derivation in test_rft_wrench.py:
    F = 2 pi zeta R^2 int_{u0}^1 (d - R + R u)(0.128 + 0.872 u^2) du, u0 = max(1 - d/R, 0)."""
    u0 = max(1 - depth / R, 0.0)
    a = depth - R
    return 2 * np.pi * zeta * R**2 * (
        a * 0.128 * (1 - u0) + R * 0.128 * (1 - u0**2) / 2
        + a * 0.872 * (1 - u0**3) / 3 + R * 0.872 * (1 - u0**4) / 4
    )


def analytic_resting_depth_m(zeta):
    """Bisection on sphere_cap_lift_n(zeta, d) = LOAD_N (the lift grows with d)."""
    lo, hi = 0.0, R
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if sphere_cap_lift_n(zeta, mid) < LOAD_N else (lo, mid)
    return 0.5 * (lo + hi)


def drop(zeta, dt, seconds, height_m=0.0, v0=(0.0, 0.0, 0.0), tilt_deg=0.0):
    """Release the foot with its lowest point height_m above the soil plane through the
    origin (normal tilted by tilt_deg about x). The body's CoM is put at the foot origin so
    xfrc_applied (force and torque at the CoM) is exactly the kernel's wrench about pos_w.
    Returns per-step arrays: depth of the lowest point below the plane (m), |F| (N),
    mechanical energy (J, KE + lunar-gravity PE)."""
    xml = f"""<mujoco><option timestep="{dt}" gravity="0 0 {-G_MOON}"/>
      <worldbody><body name="foot"><freejoint/>
        <inertial pos="0 0 0" mass="{MASS_KG}" diaginertia="{INERTIA} {INERTIA} {INERTIA}"/>
        <geom type="sphere" size="{R}" contype="0" conaffinity="0"/>
      </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    t = np.deg2rad(tilt_deg)
    normal = np.array([[0.0, -np.sin(t), np.cos(t)]])
    point = np.zeros((1, 3))
    # Lowest point of the (upright) dome is the centre minus R along z; its distance to
    # the plane along the normal is (c - R e_z) . n.
    data.qpos[:3] = [0.0, 0.0, (height_m + R * np.cos(t)) / np.cos(t)]
    data.qpos[3:7] = [1, 0, 0, 0]
    data.qvel[:3] = v0
    force = np.zeros((1, 3))
    torque = np.zeros((1, 3))
    depth = np.zeros(1)
    zeta_a = np.array([zeta])
    rot = np.zeros((1, 3, 3))
    n = int(round(seconds / dt))
    out = np.zeros((n, 3))
    for i in range(n):
        mujoco.mju_quat2Mat(rot[0].reshape(9), data.qpos[3:7])
        omega_w = rot[0] @ data.qvel[3:6]  # free joint: angular velocity in the body frame
        rft_foot_wrenches(*FACES, data.qpos[None, :3], rot, data.qvel[None, :3], omega_w[None],
                          point, normal, zeta_a, force_out=force, torque_out=torque, depth_out=depth)
        data.xfrc_applied[1, :3] = force[0]
        data.xfrc_applied[1, 3:] = torque[0]
        lowest = data.qpos[:3] + rot[0] @ np.array([0, 0, -R])
        energy = (0.5 * MASS_KG * data.qvel[:3] @ data.qvel[:3] + 0.5 * INERTIA * data.qvel[3:6] @ data.qvel[3:6]
                  + MASS_KG * G_MOON * data.qpos[2])
        out[i] = (-(lowest @ normal[0]), np.linalg.norm(force[0]), energy)
        mujoco.mj_step(model, data)
    return out


@pytest.mark.parametrize(
    "zeta, notes_depth_m, tol",
    [
        # docs/conventions.md, "Zeta units": ~20 mm for the corrected zeta; the mesh resolves it well (bands of
        # ~2-6 mm at that waterline), so 10 %.
        (2.1e5, 0.020, 0.10),
        # docs/conventions.md, "Zeta units": ~1.7 mm for the report's zeta. That is within the first two latitude
        # bands (band height h ~ d): the centroid quadrature's lift error ~(h/d)^2/4 ~ 25 %
        # and d ~ sqrt(F) makes the depth error about half of that, hence 15 %.
        (2.15e7, 0.0017, 0.15),
    ],
)
def test_dropped_foot_settles_at_the_analytic_resting_depth(zeta, notes_depth_m, tol):
    expected = analytic_resting_depth_m(zeta)
    assert expected == pytest.approx(notes_depth_m, rel=0.05)
    trace = drop(zeta, 1 / 800, seconds=3.0)
    final = trace[-200:, 0]
    assert np.ptp(final) < 0.01 * expected  # settled, not chattering
    assert final.mean() == pytest.approx(expected, rel=tol)
    assert trace[-1, 1] == pytest.approx(LOAD_N, rel=0.01)  # weight carried by RFT


def test_drop_converges_in_the_time_step():
    coarse = drop(2.1e5, 1 / 800, seconds=3.0, height_m=0.05)
    fine = drop(2.1e5, 1 / 1600, seconds=3.0, height_m=0.05)
    assert fine[-1, 0] == pytest.approx(coarse[-1, 0], rel=0.02)
    assert fine[:, 1].max() == pytest.approx(coarse[:, 1].max(), rel=0.03)
    assert fine[:, 0].max() == pytest.approx(coarse[:, 0].max(), rel=0.03)


@pytest.mark.parametrize(
    "tilt_deg, v0",
    [(0.0, (0.0, 0.0, 0.0)), (20.0, (0.0, 0.0, 0.0)), (0.0, (0.4, 0.2, 0.0)), (20.0, (0.3, -0.3, 0.0))],
)
def test_dropped_foot_never_gains_mechanical_energy(tilt_deg, v0):
    dt = 1 / 800
    trace = drop(2.1e5, dt, seconds=2.0, height_m=0.05, v0=v0, tilt_deg=tilt_deg)
    energy = trace[:, 2]
    # Tolerance: MuJoCo's semi-implicit Euler conserves a shadow energy that differs from
    # KE + PE by at most dt |F . v| / 2 per step of the applied force; with the peak force
    # and the impact speed sqrt(2 g h + v0^2) that bounds the spurious gain.
    v_impact = np.sqrt(2 * G_MOON * 0.05 + np.dot(v0, v0))
    tol = 0.5 * dt * trace[:, 1].max() * v_impact
    assert energy.max() <= energy[0] + tol
    # Impact on granular soil is strongly dissipative: most of the drop energy is gone.
    assert energy[-1] < energy[0] - 0.5 * MASS_KG * G_MOON * 0.05
