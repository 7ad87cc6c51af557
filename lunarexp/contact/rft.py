"""Granular (regolith) contact by resistive force theory (RFT), Li, Zhang & Goldman 2013.

Each face of a foot mesh below the soil surface that *leads* (moves into the medium) gets
a stress sigma = zeta x alpha(beta, gamma) x depth, alpha from Li's generic first-order
Fourier fit; force and torque are summed over the faces. World frame, z up, SI units,
quaternions w, x, y, z. Decisions taken where the report's Algorithm 1 is loose
(docs/conventions.md, one section each):

**Units of zeta ("Zeta units").** Li's fit gives alpha in N/cm^3 for depth in cm, so stress [Pa]
= alpha [N/cm^3] x 1e6 x depth [m]. The generic coefficients sum to alpha_z(0, pi/2) =
1.000, so they are also the fit normalised by the vertical-intrusion coefficient. Here
sigma_Pa = zeta_n_m3 x alpha_generic(beta, gamma) x depth_m, i.e. zeta_n_m3 *is* the
medium's alpha_z(0, pi/2) in N/m^3 (poppy seeds: 0.488 N/cm^3 = 4.88e5 N/m^3). The
report's 2.15e7 multiplied by 1e8 instead of 1e6 (presets ``contact=soft`` and
``contact=soft_report``, derivations in conf/contact/).

**Segment velocity.** v_s = v_f + omega x r, r from the foot origin to the face
centroid (rigid-body kinematics; the report wrote r x omega).

**Depth sign and slopes ("Depth sign").** depth = (p_soil - c_s) . n_soil, positive *below* the
surface, measured along the soil normal of the local plane; faces with depth <= 0 are
skipped. As in the report, the stress uses the gravity-scaled depth depth x |n_soil . e_z|
(hydrostatic-like stress grows with vertical overburden).

**Segment frame and angles.** Orthonormal: z = soil normal; x = unit
tangential (in-soil-plane) part of the segment's direction of motion, falling back to the
tangential part of the face normal (motion along the normal), then to any tangent (both
along the normal: alpha_x = 0 then, so the choice is immaterial); y = z x x. With
(n_x, n_z) and (v_x, v_z) the face normal and the velocity in that frame,
beta = atan2(n_x, -n_z) (0 = horizontal face pressing down, +pi/4 = face looking forward-
down) and gamma = atan2(-v_z, v_x) (+pi/2 = straight down), which reproduce the hand-checked
values of the generic fit (tests/contact/test_rft_alpha.py). Since v_x >= 0 by the choice of
x, gamma stays in [-pi/2, pi/2]; the kernel uses cos/sin of 2 beta and of gamma from the
vectors. The stress is alpha_z along +z (lift) and alpha_x along -x (drag opposes the
motion).

**Out-of-plane motion.** Li's model is planar. The plane is the one spanned by the soil
normal and the segment's velocity, so the velocity has no y part by construction and the
result is invariant under rotations about the soil normal. A face normal's y part only
tilts the face out of that plane: beta is taken from the in-plane normal (n_x, n_z) and
the face counts with its area seen along that in-plane normal, dA |n_xz|, so a face
turning edge-on to the plane fades out continuously; there is no force along y.

**Rest (leading faces only).** RFT is rate independent and only leading faces
(n . v_hat > ``leading_cos_min``) carry stress, so this model gives a foot at rest no force
at all: it is the yield stress of grains that move. What the grains hold below yield (a
resting foot's weight, a sideways load) is the rest state of :mod:`lunarexp.contact.rest`:
a stick anchor per foot whose spring force is capped by this model's force for the
direction in which the foot would give way. The kernel and :func:`wrench_on_flat_ground`
are Li's model alone; the environment adds the rest state.

**Bounds (stability).** Penetration along the normal is clipped to ``soil_depth_m``
(below it lies the rigid fallback ground, which MuJoCo's collision handles), and a foot's
resultant force is capped at ``max_force_n`` by scaling its whole wrench. Default cap: 10
x the robot's lunar weight (13.5 kg x 1.62 m/s^2 = 21.9 N), 218.7 N on one foot: several
times a dynamic gait's per-foot peak, while with the report's zeta (2.15e7) a fully
buried 3 cm foot would otherwise see ~2.5 kN (zeta D 2 pi R^2 (0.128 + 0.872/3)), enough to
launch the robot in one substep.
"""

from __future__ import annotations

import numpy as np
import trimesh

from lunarexp.contact.foot_mesh import hemisphere_foot, mesh_faces
from lunarexp.contact.rft_kernel import (
    A00,
    A10,
    B01,
    B11,
    BM11,
    C01,
    C11,
    CM11,
    D10,
    RFTParams,
    rft_foot_wrenches,
)
from lunarexp.robot.frames import rotmat_from_quat_wxyz

__all__ = [
    "RFTParams",
    "foot_wrenches_numpy",
    "generic_alpha",
    "hemisphere_foot",
    "rft_foot_wrenches",
    "rft_foot_wrenches_numpy",
    "rotmat_from_quat_wxyz",
    "wrench_on_flat_ground",
]


def generic_alpha(beta, gamma):
    """Li, Zhang & Goldman 2013 generic coefficients (alpha_x, alpha_z), N/cm^3 at zeta = 1.

    beta: attack angle of the face (0 horizontal, +-pi/2 vertical); gamma: intrusion angle
    of its motion (+pi/2 straight down, -pi/2 straight up, 0 horizontal); radians, any real
    values, numpy broadcasting. Angles are folded by Li's symmetries: beta is pi-periodic;
    gamma in (pi/2, pi] maps to (-beta, pi - gamma) and gamma in [-pi, -pi/2) to
    (-beta, -pi - gamma), with alpha_z unchanged and alpha_x changing sign (mirror x -> -x).
    The first-order generic series happens to satisfy these symmetries itself; the fold
    keeps the function's domain explicit. alpha_z > 0 lifts; alpha_x > 0 opposes the motion.
    """
    beta = np.asarray(beta, dtype=np.float64)
    gamma = np.asarray(gamma, dtype=np.float64)
    beta = np.mod(beta + 0.5 * np.pi, np.pi) - 0.5 * np.pi
    gamma = np.pi - np.mod(np.pi - gamma, 2.0 * np.pi)  # into (-pi, pi]
    high = gamma > 0.5 * np.pi
    low = gamma < -0.5 * np.pi
    mirrored = high | low
    beta = np.where(mirrored, -beta, beta)
    gamma = np.where(high, np.pi - gamma, np.where(low, -np.pi - gamma, gamma))
    two_b = 2.0 * beta
    alpha_z = (
        A00
        + A10 * np.cos(two_b)
        + B01 * np.sin(gamma)
        + B11 * np.sin(two_b + gamma)
        + BM11 * np.sin(gamma - two_b)
    )
    alpha_x = (
        C01 * np.cos(gamma)
        + C11 * np.cos(two_b + gamma)
        + CM11 * np.cos(gamma - two_b)
        + D10 * np.sin(two_b)
    )
    return np.where(mirrored, -alpha_x, alpha_x), alpha_z


def wrench_on_flat_ground(
    mesh: trimesh.Trimesh,
    pos_w,
    quat_wxyz,
    linvel_w,
    angvel_w,
    zeta,
    soil_surface_z: float = 0.0,
    params: RFTParams = RFTParams(),
):
    """RFT (force_w, torque_w) on one foot over flat horizontal soil with surface z =
    soil_surface_z. World frame, z up; quat_wxyz body -> world; linvel_w the velocity of the
    foot origin pos_w (m/s), angvel_w rad/s; torque about pos_w; zeta in N/m^3. This is the
    batched kernel with B = 1."""
    centroid_b, normal_b, area_m2 = mesh_faces(mesh)
    force, torque, _ = rft_foot_wrenches(
        centroid_b,
        normal_b,
        area_m2,
        np.reshape(pos_w, (1, 3)),
        rotmat_from_quat_wxyz(np.reshape(quat_wxyz, (1, 4))),
        np.reshape(linvel_w, (1, 3)),
        np.reshape(angvel_w, (1, 3)),
        np.array([[0.0, 0.0, soil_surface_z]]),
        np.array([[0.0, 0.0, 1.0]]),
        np.array([zeta], dtype=np.float64),
        params,
    )
    return force[0], torque[0]


def _unit_stress_numpy(n, u, s, leading_cos_min):
    """numpy twin of the kernel's per-face stress with trig angles: (..., 3) inputs."""
    dot = lambda a, b: np.sum(a * b, axis=-1)  # noqa: E731
    u_n = dot(u, s)
    t = u - u_n[..., None] * s
    t_len = np.linalg.norm(t, axis=-1)
    tn = n - dot(n, s)[..., None] * s
    tn_len = np.linalg.norm(tn, axis=-1)
    e_x = np.where(np.abs(s[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    te = e_x - dot(e_x, s)[..., None] * s
    use_t = t_len > 1e-9
    use_tn = ~use_t & (tn_len > 1e-9)
    x = np.where(
        use_t[..., None],
        t / np.where(use_t, t_len, 1.0)[..., None],
        np.where(
            use_tn[..., None],
            tn / np.where(use_tn, tn_len, 1.0)[..., None],
            te / np.linalg.norm(te, axis=-1, keepdims=True),
        ),
    )
    n_x, n_z = dot(n, x), dot(n, s)
    beta = np.arctan2(n_x, -n_z)
    gamma = np.arctan2(-u_n, dot(u, x))
    alpha_x, alpha_z = generic_alpha(beta, gamma)
    r = np.hypot(n_x, n_z)
    ok = (dot(n, u) > leading_cos_min) & (r > 1e-9)
    stress = r[..., None] * (alpha_z[..., None] * s - alpha_x[..., None] * x)
    return np.where(ok[..., None], stress, 0.0)


def rft_foot_wrenches_numpy(
    centroid_b,
    normal_b,
    area_m2,
    pos_w,
    rotmat_w,
    linvel_w,
    angvel_w,
    soil_point_w,
    soil_normal_w,
    zeta_n_m3,
    params: RFTParams = RFTParams(),
):
    """Vectorised numpy implementation of :func:`rft_foot_wrenches` (same arguments and
    returns), written independently with explicit atan2 angles and :func:`generic_alpha`.
    A reference for tests and the benchmark, about a thousand times slower than the kernel
    (benchmarks/rft_kernel.py)."""
    return foot_wrenches_numpy(
        _unit_stress_numpy,
        centroid_b,
        normal_b,
        area_m2,
        pos_w,
        rotmat_w,
        linvel_w,
        angvel_w,
        soil_point_w,
        soil_normal_w,
        zeta_n_m3,
        params,
    )


def foot_wrenches_numpy(
    unit_stress,
    centroid_b,
    normal_b,
    area_m2,
    pos_w,
    rotmat_w,
    linvel_w,
    angvel_w,
    soil_point_w,
    soil_normal_w,
    scale_n_m3,
    params: RFTParams = RFTParams(),
):
    """The numpy references' sum over faces in the world frame (arguments and returns of
    :func:`rft_foot_wrenches`, with ``scale_n_m3`` the medium's scale) for a model's
    ``unit_stress(n, u, s, leading_cos_min)``: its stress per unit of scale x |s_z| x depth
    on faces of outward normals n, unit velocities u over soil normals s, (..., 3), zero on
    faces that do not lead."""
    r = np.einsum("bij,fj->bfi", rotmat_w, centroid_b)
    n = np.einsum("bij,fj->bfi", rotmat_w, normal_b)
    s = np.broadcast_to(np.asarray(soil_normal_w)[:, None, :], r.shape)
    depth = np.sum((soil_point_w[:, None, :] - pos_w[:, None, :] - r) * s, axis=-1)
    v = linvel_w[:, None, :] + np.cross(angvel_w[:, None, :], r)
    speed = np.linalg.norm(v, axis=-1)
    u = v / np.where(speed > 0.0, speed, 1.0)[..., None]
    # A face at rest leads nowhere: no stress (the rest state is lunarexp.contact.rest's).
    moving = (speed > 0.0)[..., None]
    stress = np.where(moving, unit_stress(n, u, s, params.leading_cos_min), 0.0)
    k = (
        np.asarray(scale_n_m3)[:, None]
        * np.abs(s[..., 2])
        * np.clip(depth, 0.0, params.soil_depth_m)
        * area_m2[None, :]
    )
    seg = np.where((depth > 0.0)[..., None], k[..., None] * stress, 0.0)
    force = seg.sum(axis=1)
    torque = np.cross(r, seg).sum(axis=1)
    magnitude = np.linalg.norm(force, axis=-1)
    scale = np.where(
        magnitude > params.max_force_n, params.max_force_n / np.maximum(magnitude, 1e-300), 1.0
    )
    return force * scale[:, None], torque * scale[:, None], np.max(np.maximum(depth, 0.0), axis=1)
