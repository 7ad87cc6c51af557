"""A free hemisphere foot dropped on RFT soil in MuJoCo (lunar gravity, wrench through
xfrc_applied, the rest state of lunarexp.contact.rest holding it once slow): plastic resting
depth, time-step convergence, no energy gain, sideways strength up to RFT's drag."""

import mujoco
import numpy as np
import pytest

from lunarexp.contact.foot_mesh import mesh_faces
from lunarexp.contact.rest import RestState
from lunarexp.contact.rft import RFTParams, hemisphere_foot, rft_foot_wrenches
from lunarexp.contact.rft_kernel import pack_faces, rft_foot_wrenches_packed

R = 0.03
G_MOON = 1.62
LOAD_N = 13.5 * G_MOON / 4  # a quarter of the robot's lunar weight, 5.47 N
MASS_KG = LOAD_N / G_MOON
INERTIA = 0.4 * MASS_KG * R**2  # hemisphere about its flat face's centre: 2/5 m R^2
FACES = mesh_faces(hemisphere_foot(R))
PACKED = pack_faces(*FACES)
STIFFNESS_N_M = RFTParams().stick_stiffness_n_m


def sphere_cap_lift_n(zeta, depth):
    """Analytic lift of the dome pressed to depth d; derivation in test_rft_wrench.py:
    F = 2 pi zeta R^2 int_{u0}^1 (d - R + R u)(0.128 + 0.872 u^2) du, u0 = max(1 - d/R, 0)."""
    u0 = max(1 - depth / R, 0.0)
    a = depth - R
    return (
        2
        * np.pi
        * zeta
        * R**2
        * (
            a * 0.128 * (1 - u0)
            + R * 0.128 * (1 - u0**2) / 2
            + a * 0.872 * (1 - u0**3) / 3
            + R * 0.872 * (1 - u0**4) / 4
        )
    )


def analytic_resting_depth_m(zeta):
    """Bisection on sphere_cap_lift_n(zeta, d) = LOAD_N (the lift grows with d)."""
    lo, hi = 0.0, R
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if sphere_cap_lift_n(zeta, mid) < LOAD_N else (lo, mid)
    return 0.5 * (lo + hi)


def plastic_resting_depth_m(zeta, height_m=0.0):
    """Where a foot released height_m above the surface comes to rest on rigid-plastic RFT
    soil. Sinking, the soil's force is the intrusion lift F(d) at any speed, and it never
    pushes back, so the foot stops at the depth d* where the soil's work has taken the
    fall's energy: int_0^d* F(x) dx = W (height_m + d*) (bisection; the left side grows
    faster). Stopped, the foot's stick spring unloads from F(d*) to W: it rises by
    (F(d*) - W) / k."""

    def excess_j(d):
        x = np.linspace(0.0, d, 2001)
        return np.trapezoid([sphere_cap_lift_n(zeta, xi) for xi in x], x) - LOAD_N * (height_m + d)

    lo, hi = analytic_resting_depth_m(zeta), 0.2
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if excess_j(mid) < 0.0 else (lo, mid)
    d_stop = 0.5 * (lo + hi)
    return d_stop - (sphere_cap_lift_n(zeta, d_stop) - LOAD_N) / STIFFNESS_N_M


def drop(
    zeta,
    dt,
    seconds,
    height_m=0.0,
    v0=(0.0, 0.0, 0.0),
    tilt_deg=0.0,
    kernel=rft_foot_wrenches_packed,
):
    """Release the foot with its lowest point height_m above the soil plane through the
    origin (normal tilted by tilt_deg about x), on the granular model ``kernel`` (Li's RFT;
    the 3D-RFT tests pass theirs). The body's CoM is put at the foot origin so
    xfrc_applied (force and torque at the CoM) is exactly the soil's wrench about pos_w.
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
    rest = RestState(1, kernel)
    n = int(round(seconds / dt))
    out = np.zeros((n, 3))
    for i in range(n):
        mujoco.mju_quat2Mat(rot[0].reshape(9), data.qpos[3:7])
        omega_w = rot[0] @ data.qvel[3:6]  # free joint: angular velocity in the body frame
        rest.wrenches(
            PACKED,
            data.qpos[None, :3],
            rot,
            data.qvel[None, :3],
            omega_w[None],
            point,
            normal,
            zeta_a,
            RFTParams(),
            force,
            torque,
            depth,
        )
        data.xfrc_applied[1, :3] = force[0]
        data.xfrc_applied[1, 3:] = torque[0]
        lowest = data.qpos[:3] + rot[0] @ np.array([0, 0, -R])
        energy = (
            0.5 * MASS_KG * data.qvel[:3] @ data.qvel[:3]
            + 0.5 * INERTIA * data.qvel[3:6] @ data.qvel[3:6]
            + MASS_KG * G_MOON * data.qpos[2]
        )
        out[i] = (-(lowest @ normal[0]), np.linalg.norm(force[0]), energy)
        mujoco.mj_step(model, data)
    return out


@pytest.mark.parametrize(
    "zeta, derived_depth_m, tol",
    [
        # docs/conventions.md, "Zeta units": ~20 mm static depth for the corrected zeta. The
        # foot stops near 35 mm, below R, where the whole dome is in and the mesh resolves
        # the lift well (bands of ~2-6 mm at 20 mm), so 10 %.
        (2.1e5, 0.020, 0.10),
        # docs/conventions.md, "Zeta units": ~1.7 mm static depth for the report's zeta; the
        # foot stops near 3 mm, within the first latitude bands (band height h ~ d): the
        # centroid quadrature's lift error ~(h/d)^2/4 ~ 25 % and d ~ sqrt(F) makes the
        # depth error about half of that, hence 15 %.
        (2.15e7, 0.0017, 0.15),
    ],
)
def test_foot_released_at_the_surface_rests_at_the_plastic_depth(zeta, derived_depth_m, tol):
    static = analytic_resting_depth_m(zeta)
    assert static == pytest.approx(derived_depth_m, rel=0.05)
    expected = plastic_resting_depth_m(zeta)
    # For F ~ d^2 the plastic depth would be sqrt(3) x static: the grains do not push back.
    assert 1.5 * static < expected < 1.9 * static
    trace = drop(zeta, 1 / 800, seconds=3.0)
    final = trace[-200:, 0]
    assert np.ptp(final) < 0.01 * expected  # settled, not chattering
    assert final.mean() == pytest.approx(expected, rel=tol)
    assert trace[-1, 1] == pytest.approx(LOAD_N, rel=0.01)  # weight carried by the soil
    # Once stopped it rose by no more than the stick spring's unloading, (F - W) / k.
    deepest = trace[:, 0].max()
    assert final.mean() >= deepest - sphere_cap_lift_n(zeta, deepest) / STIFFNESS_N_M


def settle_then_push(zeta, share_of_drag, dt=1 / 800):
    """The upright foot on three slide joints (it translates, as a foot held by its leg
    does, and cannot tilt) released at the surface, settled for 2 s, then pushed along +x
    with a force ramped over 0.25 s to share_of_drag x D and held 0.5 s, D the drag RFT
    gives the foot at its settled depth when it moves along +x (at any speed). Returns
    (x travelled during the push (m), the push (N))."""
    xml = f"""<mujoco><option timestep="{dt}" gravity="0 0 {-G_MOON}"/>
      <worldbody><body name="foot" pos="0 0 {R}">
        <joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 1 0"/>
        <joint type="slide" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="{MASS_KG}" diaginertia="{INERTIA} {INERTIA} {INERTIA}"/>
      </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    rest = RestState(1)
    force, torque, depth = np.zeros((1, 3)), np.zeros((1, 3)), np.zeros(1)
    soil = (np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]), np.array([zeta]))
    push_n, x_start = 0.0, 0.0
    for i in range(int(round(2.75 / dt))):
        t = i * dt
        pos = np.array([[0.0, 0.0, R]]) + data.qpos
        if i == int(round(2.0 / dt)):
            probe = rft_foot_wrenches(
                *FACES, pos, np.eye(3)[None], np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 3)), *soil
            )[0]
            push_n, x_start = -share_of_drag * probe[0, 0], data.qpos[0]
        rest.wrenches(
            PACKED,
            pos,
            np.eye(3)[None],
            data.qvel[None, :],
            np.zeros((1, 3)),
            *soil,
            RFTParams(),
            force,
            torque,
            depth,
        )
        data.xfrc_applied[1, :3] = force[0] + [push_n * min(max(t - 2.0, 0.0) / 0.25, 1.0), 0, 0]
        mujoco.mj_step(model, data)
    return data.qpos[0] - x_start, push_n


@pytest.mark.parametrize("share_of_drag", [0.95, 1.05])
def test_resting_foot_holds_a_sideways_push_up_to_rft_drag(share_of_drag):
    # Below D the foot sticks: the stick spring gives way by H / k, at most 2 H / k with a
    # dynamic overshoot (0.12 mm here). Above D it slides at RFT's drag: the push passes D
    # 0.24 s into the ramp, so for the last ~0.5 s (H - D) / m, about 0.05 x 3.2 N / 3.4 kg
    # = 0.047 m/s^2, moves it a t^2 / 2 ~ 6 mm: more than 3 mm, 25 times the stuck bound.
    moved_m, push_n = settle_then_push(2.1e5, share_of_drag)
    assert push_n > 0.5 * LOAD_N  # deep in the soil, the dome's drag is of its load's order
    if share_of_drag < 1.0:
        assert 0.0 < moved_m < 2 * push_n / STIFFNESS_N_M
    else:
        assert moved_m > 0.003


def test_drop_converges_in_the_time_step():
    coarse = drop(2.1e5, 1 / 800, seconds=3.0, height_m=0.05)
    fine = drop(2.1e5, 1 / 1600, seconds=3.0, height_m=0.05)
    assert fine[-1, 0] == pytest.approx(coarse[-1, 0], rel=0.02)
    assert fine[:, 1].max() == pytest.approx(coarse[:, 1].max(), rel=0.03)
    assert fine[:, 0].max() == pytest.approx(coarse[:, 0].max(), rel=0.03)


@pytest.mark.parametrize(
    "tilt_deg, v0",
    [
        (0.0, (0.0, 0.0, 0.0)),
        (20.0, (0.0, 0.0, 0.0)),
        (0.0, (0.4, 0.2, 0.0)),
        (20.0, (0.3, -0.3, 0.0)),
    ],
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
