"""Batched resistive-force-theory (RFT) foot wrenches, compiled with numba.

This is the per-substep hot path of the soft-contact environments: B feet (num_envs x 4,
flattened) against one triangulated foot mesh of F faces. The model and its conventions
are documented in :mod:`lunarexp.contact.rft`; this module only implements them.

Frames and units: world frame, z up; SI units throughout (m, m/s, rad/s, N, N m, N/m^3).
The soil under each foot is taken as locally *planar* (a point on the surface and its unit
normal, pointing out of the soil, evaluated by the caller at the foot's xy): the foot is
~3 cm across while the terrain's wavelengths are metres, so the curvature of the surface
under one foot is negligible.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

# Li, Zhang & Goldman 2013 generic fit (N/cm^3 at zeta = 1). The nine coefficients sum so
# that alpha_z(0, pi/2) = 1.000 exactly, so the same numbers are the fit normalised by the
# medium's vertical-intrusion coefficient; zeta_n_m3 carries the medium's scale.
A00, A10, B01, B11, BM11 = 0.206, 0.169, 0.358, 0.212, 0.055
C01, C11, CM11, D10 = 0.253, -0.124, 0.007, 0.088

# Below this length a unit vector's tangential part is treated as vanishing.
_TANGENT_EPS = 1e-9


class RFTParams(NamedTuple):
    """Tunables of the RFT contact model (immutable; defaults are the project's choice).

    See the module docstring of :mod:`lunarexp.contact.rft` for the derivations.
    """

    soil_depth_m: float = 0.05
    """Thickness of the granular layer over the rigid fallback ground (report: 0.05 m).
    Penetration along the soil normal is clipped to it: deeper than that the rigid ground,
    handled by MuJoCo's collision, bears the load, not the granular medium."""

    max_force_n: float = 218.7
    """Per-foot cap on the resultant force; above it the whole wrench (force and torque)
    is scaled down. Default: ten times the whole robot's lunar weight, 10 x 13.5 kg x 1.62
    m/s^2 = 218.7 N."""

    v_static_m_s: float = 0.05
    """Speed scale of the rest regularisation. A segment moving at speed s gets the share
    min(s / v_static, 1) of its rate-independent RFT stress and the rest of the stress of a
    static intrusion along -soil_normal, so a foot at rest is supported. 0 disables it
    (pure RFT: no support at rest)."""

    leading_cos_min: float = 1e-6
    """A face leads when (outward normal) . (unit direction of motion) exceeds this."""


@njit(cache=True, fastmath=False)
def _unit_stress(n0, n1, n2, u0, u1, u2, s0, s1, s2, leading_cos_min):
    """World-frame RFT stress on one face per unit (zeta x depth), face normal n, unit
    motion direction u, unit soil normal s. Returns 0 for a trailing face."""
    if n0 * u0 + n1 * u1 + n2 * u2 <= leading_cos_min:
        return 0.0, 0.0, 0.0
    u_n = u0 * s0 + u1 * s1 + u2 * s2
    t0 = u0 - u_n * s0
    t1 = u1 - u_n * s1
    t2 = u2 - u_n * s2
    t_len = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    if t_len <= _TANGENT_EPS:
        # Motion along the soil normal: the plane of Li's model is the one holding the
        # face normal; if that is also normal to the soil any tangent gives alpha_x = 0.
        n_n = n0 * s0 + n1 * s1 + n2 * s2
        t0 = n0 - n_n * s0
        t1 = n1 - n_n * s1
        t2 = n2 - n_n * s2
        t_len = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
        if t_len <= _TANGENT_EPS:
            if abs(s0) < 0.9:
                t0, t1, t2 = 1.0 - s0 * s0, -s0 * s1, -s0 * s2
            else:
                t0, t1, t2 = -s1 * s0, 1.0 - s1 * s1, -s1 * s2
            t_len = np.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    x0 = t0 / t_len
    x1 = t1 / t_len
    x2 = t2 / t_len
    # Segment frame (x, y = s cross x, z = s). u has no y part by the choice of x, so
    # (u.x, u.s) is the unit in-plane velocity: gamma = atan2(-u_z, u_x) in [-pi/2, pi/2].
    cos_g = u0 * x0 + u1 * x1 + u2 * x2
    sin_g = -u_n
    n_x = n0 * x0 + n1 * x1 + n2 * x2
    n_z = n0 * s0 + n1 * s1 + n2 * s2
    r2 = n_x * n_x + n_z * n_z
    if r2 <= _TANGENT_EPS * _TANGENT_EPS:
        return 0.0, 0.0, 0.0
    # beta = atan2(n_x, -n_z) of the in-plane normal; only 2 beta enters the fit, so its
    # pi-periodicity is automatic.
    cos_2b = (n_z * n_z - n_x * n_x) / r2
    sin_2b = -2.0 * n_x * n_z / r2
    alpha_z = (
        A00
        + A10 * cos_2b
        + B01 * sin_g
        + B11 * (sin_2b * cos_g + cos_2b * sin_g)
        + BM11 * (sin_g * cos_2b - cos_g * sin_2b)
    )
    alpha_x = (
        C01 * cos_g
        + C11 * (cos_g * cos_2b - sin_g * sin_2b)
        + CM11 * (cos_g * cos_2b + sin_g * sin_2b)
        + D10 * sin_2b
    )
    # |n_xz| = area of the face seen along its in-plane normal (out-of-plane tilt).
    r = np.sqrt(r2)
    return (
        r * (alpha_z * s0 - alpha_x * x0),
        r * (alpha_z * s1 - alpha_x * x1),
        r * (alpha_z * s2 - alpha_x * x2),
    )


@njit(parallel=True, fastmath=False, cache=True)
def _foot_wrenches(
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
    soil_depth_m,
    max_force_n,
    v_static_m_s,
    leading_cos_min,
    force_w,
    torque_w,
    depth_m,
):
    n_faces = centroid_b.shape[0]
    r_bound = 0.0
    for f in range(n_faces):
        c = centroid_b[f]
        r_bound = max(r_bound, np.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]))
    for b in prange(pos_w.shape[0]):
        s0, s1, s2 = soil_normal_w[b, 0], soil_normal_w[b, 1], soil_normal_w[b, 2]
        p0, p1, p2 = pos_w[b, 0], pos_w[b, 1], pos_w[b, 2]
        height = (
            (p0 - soil_point_w[b, 0]) * s0
            + (p1 - soil_point_w[b, 1]) * s1
            + (p2 - soil_point_w[b, 2]) * s2
        )
        f0 = f1 = f2 = 0.0
        m0 = m1 = m2 = 0.0
        deepest = 0.0
        if height < r_bound:
            rot = rotmat_w[b]
            v0, v1, v2 = linvel_w[b, 0], linvel_w[b, 1], linvel_w[b, 2]
            w0, w1, w2 = angvel_w[b, 0], angvel_w[b, 1], angvel_w[b, 2]
            stress_scale = zeta_n_m3[b] * abs(s2)
            for f in range(n_faces):
                c = centroid_b[f]
                r0 = rot[0, 0] * c[0] + rot[0, 1] * c[1] + rot[0, 2] * c[2]
                r1 = rot[1, 0] * c[0] + rot[1, 1] * c[1] + rot[1, 2] * c[2]
                r2 = rot[2, 0] * c[0] + rot[2, 1] * c[1] + rot[2, 2] * c[2]
                depth = -height - (r0 * s0 + r1 * s1 + r2 * s2)
                if depth <= 0.0:
                    continue
                deepest = max(deepest, depth)
                nb = normal_b[f]
                n0 = rot[0, 0] * nb[0] + rot[0, 1] * nb[1] + rot[0, 2] * nb[2]
                n1 = rot[1, 0] * nb[0] + rot[1, 1] * nb[1] + rot[1, 2] * nb[2]
                n2 = rot[2, 0] * nb[0] + rot[2, 1] * nb[1] + rot[2, 2] * nb[2]
                vs0 = v0 + w1 * r2 - w2 * r1
                vs1 = v1 + w2 * r0 - w0 * r2
                vs2 = v2 + w0 * r1 - w1 * r0
                speed = np.sqrt(vs0 * vs0 + vs1 * vs1 + vs2 * vs2)
                # v_static = 0 is pure RFT: full share for any motion, no static part.
                share = min(speed / v_static_m_s, 1.0) if v_static_m_s > 0.0 else 1.0
                e0 = e1 = e2 = 0.0
                if speed > 0.0:
                    e0, e1, e2 = _unit_stress(
                        n0, n1, n2, vs0 / speed, vs1 / speed, vs2 / speed,
                        s0, s1, s2, leading_cos_min,
                    )
                    e0 *= share
                    e1 *= share
                    e2 *= share
                if share < 1.0:
                    q0, q1, q2 = _unit_stress(
                        n0, n1, n2, -s0, -s1, -s2, s0, s1, s2, leading_cos_min
                    )
                    e0 += (1.0 - share) * q0
                    e1 += (1.0 - share) * q1
                    e2 += (1.0 - share) * q2
                k = stress_scale * min(depth, soil_depth_m) * area_m2[f]
                g0 = k * e0
                g1 = k * e1
                g2 = k * e2
                f0 += g0
                f1 += g1
                f2 += g2
                m0 += r1 * g2 - r2 * g1
                m1 += r2 * g0 - r0 * g2
                m2 += r0 * g1 - r1 * g0
            magnitude = np.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
            if magnitude > max_force_n:
                scale = max_force_n / magnitude
                f0 *= scale
                f1 *= scale
                f2 *= scale
                m0 *= scale
                m1 *= scale
                m2 *= scale
        force_w[b, 0] = f0
        force_w[b, 1] = f1
        force_w[b, 2] = f2
        torque_w[b, 0] = m0
        torque_w[b, 1] = m1
        torque_w[b, 2] = m2
        depth_m[b] = deepest


def _as_f64(name, array, shape):
    out = np.ascontiguousarray(array, dtype=np.float64)
    if out.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {out.shape}")
    return out


def rft_foot_wrenches(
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
    force_out=None,
    torque_out=None,
    depth_out=None,
):
    """RFT force and torque on B identical mesh feet over locally planar soil.

    Args:
        centroid_b, normal_b, area_m2: the foot mesh's faces in the foot (body) frame,
            (F, 3) m, (F, 3) unit outward normals, (F,) m^2 (see ``foot_mesh.mesh_faces``).
        pos_w: (B, 3) world position of each foot frame's origin, m.
        rotmat_w: (B, 3, 3) rotation body -> world (columns are the body axes in world).
        linvel_w: (B, 3) world-frame velocity of the foot origin ``pos_w``, m/s.
        angvel_w: (B, 3) world-frame angular velocity, rad/s.
        soil_point_w: (B, 3) a point on the soil surface below each foot, m.
        soil_normal_w: (B, 3) unit soil normal there, pointing out of the soil (up).
            The surface is taken as the plane through that point (see module docstring).
        zeta_n_m3: (B,) stress density of the medium, N/m^3 (alpha_z(0, pi/2) of it).
        params: model tunables.
        force_out, torque_out, depth_out: optional preallocated float64 outputs of shapes
            (B, 3), (B, 3), (B,), written in place and returned.

    Returns:
        force_w (B, 3) N and torque_w (B, 3) N m about ``pos_w``, world frame, exerted by the
        soil on the foot; depth_m (B,) the deepest face-centroid penetration along the soil
        normal (unclipped; 0 when nothing is below the surface).

    Deterministic: each foot is summed serially in face order, so the result does not
    depend on the number of numba threads.
    """
    centroid_b = np.ascontiguousarray(centroid_b, dtype=np.float64)
    n_faces = centroid_b.shape[0]
    normal_b = _as_f64("normal_b", normal_b, (n_faces, 3))
    area_m2 = _as_f64("area_m2", area_m2, (n_faces,))
    pos_w = np.ascontiguousarray(pos_w, dtype=np.float64)
    n_feet = pos_w.shape[0]
    rotmat_w = _as_f64("rotmat_w", rotmat_w, (n_feet, 3, 3))
    linvel_w = _as_f64("linvel_w", linvel_w, (n_feet, 3))
    angvel_w = _as_f64("angvel_w", angvel_w, (n_feet, 3))
    soil_point_w = _as_f64("soil_point_w", soil_point_w, (n_feet, 3))
    soil_normal_w = _as_f64("soil_normal_w", soil_normal_w, (n_feet, 3))
    zeta_n_m3 = _as_f64("zeta_n_m3", np.broadcast_to(zeta_n_m3, (n_feet,)), (n_feet,))
    force_w = np.empty((n_feet, 3)) if force_out is None else force_out
    torque_w = np.empty((n_feet, 3)) if torque_out is None else torque_out
    depth_m = np.empty(n_feet) if depth_out is None else depth_out
    _foot_wrenches(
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
        float(params.soil_depth_m),
        float(params.max_force_n),
        float(params.v_static_m_s),
        float(params.leading_cos_min),
        force_w,
        torque_w,
        depth_m,
    )
    return force_w, torque_w, depth_m
