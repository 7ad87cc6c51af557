"""Batched resistive-force-theory (RFT) foot wrenches, compiled with numba.

This is the per-substep hot path of the soft-contact environments: B feet (num_envs x 4,
flattened) against one triangulated foot mesh of F faces. The model and its conventions
are documented in :mod:`lunarexp.contact.rft`; this module only implements them.

Frames and units: world frame, z up; SI units throughout (m, m/s, rad/s, N, N m, N/m^3).
The soil under each foot is taken as locally *planar* (a point on the surface and its unit
normal, pointing out of the soil, evaluated by the caller at the foot's xy): the foot is
~3 cm across while the terrain's wavelengths are metres, so the curvature of the surface
under one foot is negligible.

How it is fast (``benchmarks/rft_kernel.py``, ``benchmarks/env_step.py``):

- Per foot, the soil normal and the foot's velocities are turned into the foot frame once;
  the faces are never rotated, and the wrench is turned back once.
- Faces are sorted by height in the foot frame and boxed in chunks (:class:`FacePack`); a
  foot visits only the span of chunks whose boxes reach into the soil.
- The face loop is branch-free (selects), uses no trig (cos/sin of 2 beta and gamma come
  from dot products) and runs in **float32**, so LLVM vectorises it 8 faces wide. Inputs,
  per-foot totals, the force cap and the outputs stay float64. Rounding: a foot's wrench
  agrees with a float64 evaluation to ~1e-7 of its force typically, and within the
  summation bound ~F x 6e-8 (4e-5 for 688 faces) always, far below the model's own error.
- Feet with no chunk in the soil cost a few dozen operations.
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
    """Rest state (:mod:`lunarexp.contact.rest`, not this kernel): a foot in the soil whose
    origin moves slower than this is held by its stick anchor, its force capped by the RFT
    yield force at its depth. 0 disables it (pure RFT: no support at rest)."""

    stick_stiffness_n_m: float = 5.0e4
    """Rest state: stiffness of the spring that holds a resting foot at its anchor, N/m."""

    stick_damping_n_s_m: float = 20.0
    """Rest state: damping of that spring, N s/m."""

    leading_cos_min: float = 1e-6
    """A face leads when (outward normal) . (unit direction of motion) exceeds this."""


def _as_f64(name, array, shape):
    out = np.ascontiguousarray(array, dtype=np.float64)
    if out.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {out.shape}")
    return out


class FacePack(NamedTuple):
    """A foot mesh's faces laid out for the kernel (build with :func:`pack_faces`).

    Faces are sorted by centroid height in the foot frame, then by azimuth, and cut into
    C chunks of ``CHUNK_FACES`` consecutive faces (the last one padded with zero-area
    faces), each with the axis-aligned box of its centroids. A foot's face loop runs over
    the span of chunks whose boxes reach into the soil; for a foot near upright the chunks
    are thin horizontal bands and that span is the run of bands below the surface.
    """

    soa: np.ndarray
    """(7, C x CHUNK_FACES) float32: centroid x, y, z (m), unit outward normal x, y, z,
    area (m^2), foot frame, one row each (structure of arrays, for the vector loop)."""
    chunk_centre_b: np.ndarray
    """(C, 3) float64: centre of chunk k's centroid box, m."""
    chunk_half_m: np.ndarray
    """(C, 3) float64: half extents of that box, m."""


CHUNK_FACES = 16


def pack_faces(centroid_b, normal_b, area_m2) -> FacePack:
    """:class:`FacePack` of the faces (F, 3) m, (F, 3) unit normals, (F,) m^2, foot frame."""
    centroid_b = np.asarray(centroid_b, dtype=np.float64)
    n_faces = centroid_b.shape[0] if centroid_b.ndim == 2 else -1
    if centroid_b.shape != (n_faces, 3) or n_faces < 1:
        raise ValueError(f"centroid_b must have shape (F, 3) with F >= 1, got {centroid_b.shape}")
    normal_b = _as_f64("normal_b", normal_b, (n_faces, 3))
    area_m2 = _as_f64("area_m2", area_m2, (n_faces,))
    azimuth = np.arctan2(centroid_b[:, 1], centroid_b[:, 0])
    order = np.lexsort((azimuth, np.round(centroid_b[:, 2], 9)))
    n_chunks = -(-n_faces // CHUNK_FACES)
    pad = n_chunks * CHUNK_FACES - n_faces
    # Padding repeats the last face's centroid (the boxes stay tight) with zero area.
    centroid = np.vstack([centroid_b[order], np.repeat(centroid_b[order[-1:]], pad, axis=0)])
    normal = np.vstack([normal_b[order], np.tile([0.0, 0.0, 1.0], (pad, 1))])
    area = np.concatenate([area_m2[order], np.zeros(pad)])
    soa = np.vstack([centroid.T, normal.T, area[None, :]])
    boxes = centroid.reshape(n_chunks, CHUNK_FACES, 3)
    lo, hi = boxes.min(axis=1), boxes.max(axis=1)
    return FacePack(np.ascontiguousarray(soa, dtype=np.float32), 0.5 * (lo + hi), 0.5 * (hi - lo))


# float32 copies of the constants the face loop uses: a float64 scalar would promote the
# whole loop to float64 and halve its vector width.
_F32 = np.float32
_Z, _ONE, _TWO, _TINY2 = _F32(0.0), _F32(1.0), _F32(2.0), _F32(1e-36)
_EPS2 = _F32(_TANGENT_EPS * _TANGENT_EPS)
_A00, _A10, _B01, _B11, _BM11 = _F32(A00), _F32(A10), _F32(B01), _F32(B11), _F32(BM11)
_C01, _C11, _CM11, _D10 = _F32(C01), _F32(C11), _F32(CM11), _F32(D10)


# Not cached on disk: with "reassoc" (needed to vectorise the sums) a fresh compile and
# numba's cached object code summed in different orders (measured: 1e-5 N apart), so a run
# recorded by the process that compiled did not replay in the next one. Compiling in every
# process (~7 s) gives every process the same code.
@njit(parallel=True, fastmath=True, error_model="numpy", cache=False)
def _foot_wrenches(
    soa,
    chunk_centre_b,
    chunk_half_m,
    pos_w,
    rotmat_w,
    linvel_w,
    angvel_w,
    soil_point_w,
    soil_normal_w,
    zeta_n_m3,
    soil_depth_m,
    max_force_n,
    leading_cos_min,
    normal_sign,
    force_w,
    torque_w,
    depth_m,
    normal_force_w,
):
    fcx, fcy, fcz = soa[0], soa[1], soa[2]
    fnx, fny, fnz = soa[3], soa[4], soa[5]
    farea = soa[6]
    n_chunks = chunk_centre_b.shape[0]
    r_bound = 0.0
    for k in range(n_chunks):
        cc, ch = chunk_centre_b[k], chunk_half_m[k]
        r_bound = max(r_bound, np.sqrt((abs(cc[0]) + ch[0]) ** 2 + (abs(cc[1]) + ch[1]) ** 2
                                       + (abs(cc[2]) + ch[2]) ** 2))
    soil_depth = _F32(soil_depth_m)
    lead_min = _F32(leading_cos_min)
    for b in prange(pos_w.shape[0]):
        sw0, sw1, sw2 = soil_normal_w[b, 0], soil_normal_w[b, 1], soil_normal_w[b, 2]
        height = (
            (pos_w[b, 0] - soil_point_w[b, 0]) * sw0
            + (pos_w[b, 1] - soil_point_w[b, 1]) * sw1
            + (pos_w[b, 2] - soil_point_w[b, 2]) * sw2
        )
        f0 = f1 = f2 = 0.0
        m0 = m1 = m2 = 0.0
        p0 = p1 = p2 = 0.0  # normal probe
        deepest = 0.0
        rot = rotmat_w[b]
        if height < r_bound:
            # Everything per face happens in the foot frame, x_b = R^T x_w, in float32: the
            # reference turns the faces into the world instead (r, n = R c, R n_b there).
            s0 = _F32(rot[0, 0] * sw0 + rot[1, 0] * sw1 + rot[2, 0] * sw2)
            s1 = _F32(rot[0, 1] * sw0 + rot[1, 1] * sw1 + rot[2, 1] * sw2)
            s2 = _F32(rot[0, 2] * sw0 + rot[1, 2] * sw1 + rot[2, 2] * sw2)
            lw0, lw1, lw2 = linvel_w[b, 0], linvel_w[b, 1], linvel_w[b, 2]
            v0 = _F32(rot[0, 0] * lw0 + rot[1, 0] * lw1 + rot[2, 0] * lw2)
            v1 = _F32(rot[0, 1] * lw0 + rot[1, 1] * lw1 + rot[2, 1] * lw2)
            v2 = _F32(rot[0, 2] * lw0 + rot[1, 2] * lw1 + rot[2, 2] * lw2)
            aw0, aw1, aw2 = angvel_w[b, 0], angvel_w[b, 1], angvel_w[b, 2]
            w0 = _F32(rot[0, 0] * aw0 + rot[1, 0] * aw1 + rot[2, 0] * aw2)
            w1 = _F32(rot[0, 1] * aw0 + rot[1, 1] * aw1 + rot[2, 1] * aw2)
            w2 = _F32(rot[0, 2] * aw0 + rot[1, 2] * aw1 + rot[2, 2] * aw2)
            stress_scale = _F32(zeta_n_m3[b] * abs(sw2))  # the reference's zeta |s_z| in k
            # Normal probe: a unit translation u = -sign x s without spin. In the plane of s
            # and a face normal n: x = q / |q|, cos_g = 0, sin_g = sign, |n_xz| = 1,
            # cos 2 beta = 2 n_s^2 - 1, so Li's stress is alpha_z s + 2 n_s (D10 + sign (C-11
            # - C11)) q with alpha_z = A00 + sign B01 + (A10 + sign (B11 + B-11)) cos 2 beta.
            sign = _F32(normal_sign[b])
            nz0 = _A00 + sign * _B01
            nz2 = _A10 + sign * (_B11 + _BM11)
            nxc = _TWO * (_D10 + sign * (_CM11 - _C11))
            neg_height = _F32(-height)
            # A chunk's centroids lie in its box, so its deepest one is within +-reach of
            # the box centre's depth. The deepest centroid overall is searched (scalar,
            # after the vectorised sums) only in chunks that can beat the best floor.
            floor = 0.0
            k_lo, k_hi = n_chunks, 0
            for k in range(n_chunks):
                cc, ch = chunk_centre_b[k], chunk_half_m[k]
                reach = ch[0] * abs(s0) + ch[1] * abs(s1) + ch[2] * abs(s2)
                centre_depth = -height - (cc[0] * s0 + cc[1] * s1 + cc[2] * s2)
                floor = max(floor, centre_depth - reach)
                if centre_depth + reach > 0.0:  # part of the chunk's box is in the soil
                    k_lo = min(k_lo, k)
                    k_hi = k + 1
            # One vectorised pass over the span of chunks that reach into the soil (for a
            # near-upright foot, a run of the lowest bands); faces above the soil in it
            # contribute exactly 0.
            lo = k_lo * CHUNK_FACES
            hi = max(k_hi * CHUNK_FACES, lo)
            kx, ky, kz = fcx[lo:hi], fcy[lo:hi], fcz[lo:hi]
            kn0, kn1, kn2 = fnx[lo:hi], fny[lo:hi], fnz[lo:hi]
            karea = farea[lo:hi]
            g0 = g1 = g2 = h0 = h1 = h2 = _Z
            gn0 = gn1 = gn2 = _Z
            for f in range(hi - lo):
                c0, c1, c2 = kx[f], ky[f], kz[f]
                n0, n1, n2 = kn0[f], kn1[f], kn2[f]
                depth = neg_height - (c0 * s0 + c1 * s1 + c2 * s2)  # reference: depth
                # Face velocity v + w x c (reference: v), split along the soil normal and in
                # its plane.
                u0 = v0 + w1 * c2 - w2 * c1
                u1 = v1 + w2 * c0 - w0 * c2
                u2 = v2 + w0 * c1 - w1 * c0
                u_s = u0 * s0 + u1 * s1 + u2 * s2
                t0 = u0 - u_s * s0
                t1 = u1 - u_s * s1
                t2 = u2 - u_s * s2
                tt = t0 * t0 + t1 * t1 + t2 * t2
                speed2 = tt + u_s * u_s
                inv_speed = _ONE / np.sqrt(max(speed2, _TINY2))
                speed = speed2 * inv_speed
                n_s = n0 * s0 + n1 * s1 + n2 * s2
                n_u = n0 * u0 + n1 * u1 + n2 * u2
                q0 = n0 - n_s * s0  # in-soil-plane part of the face normal, |q|^2 = 1 - n_s^2
                q1 = n1 - n_s * s1
                q2 = n2 - n_s * s2
                qq = max(_ONE - n_s * n_s, _Z)
                # Segment x axis (unnormalised): tangential motion t, else the normal's part q
                # (reference: the frame built in _unit_stress_numpy, with atan2 angles).
                use_t = tt > _EPS2 * speed2
                x0 = t0 if use_t else q0
                x1 = t1 if use_t else q1
                x2 = t2 if use_t else q2
                xx = tt if use_t else qq
                inv_x = _ONE / np.sqrt(max(xx, _TINY2))
                x_len = xx * inv_x
                cos_g = x_len * inv_speed if use_t else _Z
                sin_g = -u_s * inv_speed
                n_x = ((n_u - n_s * u_s) if use_t else qq) * inv_x  # n . x_hat
                r2 = n_x * n_x + n_s * n_s
                inv_r = _ONE / np.sqrt(max(r2, _TINY2))
                r = r2 * inv_r  # |n_xz|, the face's area factor in the plane
                rc = (n_s * n_s - n_x * n_x) * inv_r  # |n_xz| cos 2 beta
                rs = -_TWO * n_x * n_s * inv_r  # |n_xz| sin 2 beta
                # Li's series (see generic_alpha), regrouped by r, rc, rs; all times |n_xz|
                # (reference: generic_alpha(beta, gamma) times the in-plane area factor).
                alpha_z = (r * (_A00 + _B01 * sin_g) + rc * (_A10 + (_B11 + _BM11) * sin_g)
                           + rs * cos_g * (_B11 - _BM11))
                alpha_x = (cos_g * (_C01 * r + (_C11 + _CM11) * rc)
                           + rs * (_D10 + (_CM11 - _C11) * sin_g))
                # Leading, moving faces only (reference: leading_cos_min in _unit_stress_numpy,
                # "moving"); stress k x (alpha_z s - alpha_x x_hat) with the clipped depth (k).
                leads = (n_u > lead_min * speed) & (speed > _Z) & (r2 > _EPS2)
                k_depth = stress_scale * min(depth, soil_depth) * karea[f]
                k_depth = k_depth if depth > _Z else _Z
                kk = k_depth if leads else _Z
                drag = alpha_x * inv_x
                e0 = kk * (alpha_z * s0 - drag * x0)
                e1 = kk * (alpha_z * s1 - drag * x1)
                e2 = kk * (alpha_z * s2 - drag * x2)
                g0 += e0
                g1 += e1
                g2 += e2
                h0 += c1 * e2 - c2 * e1  # torque c x e about the foot origin (reference: r x seg)
                h1 += c2 * e0 - c0 * e2
                h2 += c0 * e1 - c1 * e0
                kn = k_depth if -sign * n_s > lead_min else _Z  # sign 0: no face leads
                lift_n = kn * (nz0 + nz2 * (_TWO * n_s * n_s - _ONE))
                side_n = kn * nxc * n_s
                gn0 += lift_n * s0 + side_n * q0
                gn1 += lift_n * s1 + side_n * q1
                gn2 += lift_n * s2 + side_n * q2
            f0 += g0
            f1 += g1
            f2 += g2
            m0 += h0
            m1 += h1
            m2 += h2
            p0 += gn0
            p1 += gn1
            p2 += gn2
            for k in range(n_chunks):
                cc, ch = chunk_centre_b[k], chunk_half_m[k]
                reach = ch[0] * abs(s0) + ch[1] * abs(s1) + ch[2] * abs(s2)
                if -height - (cc[0] * s0 + cc[1] * s1 + cc[2] * s2) + reach < floor:
                    continue
                for f in range(k * CHUNK_FACES, (k + 1) * CHUNK_FACES):
                    depth = -height - (fcx[f] * s0 + fcy[f] * s1 + fcz[f] * s2)
                    deepest = max(deepest, depth)  # reference: max(depth, 0) over faces
            # The whole wrench scaled to the force cap (reference: scale).
            magnitude = np.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
            if magnitude > max_force_n:
                scale = max_force_n / magnitude
                f0 *= scale
                f1 *= scale
                f2 *= scale
                m0 *= scale
                m1 *= scale
                m2 *= scale
            magnitude = np.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
            if magnitude > max_force_n:
                scale = max_force_n / magnitude
                p0 *= scale
                p1 *= scale
                p2 *= scale
        # Back to the world frame: x_w = R x_b.
        force_w[b, 0] = rot[0, 0] * f0 + rot[0, 1] * f1 + rot[0, 2] * f2
        force_w[b, 1] = rot[1, 0] * f0 + rot[1, 1] * f1 + rot[1, 2] * f2
        force_w[b, 2] = rot[2, 0] * f0 + rot[2, 1] * f1 + rot[2, 2] * f2
        torque_w[b, 0] = rot[0, 0] * m0 + rot[0, 1] * m1 + rot[0, 2] * m2
        torque_w[b, 1] = rot[1, 0] * m0 + rot[1, 1] * m1 + rot[1, 2] * m2
        torque_w[b, 2] = rot[2, 0] * m0 + rot[2, 1] * m1 + rot[2, 2] * m2
        depth_m[b] = deepest
        normal_force_w[b, 0] = rot[0, 0] * p0 + rot[0, 1] * p1 + rot[0, 2] * p2
        normal_force_w[b, 1] = rot[1, 0] * p0 + rot[1, 1] * p1 + rot[1, 2] * p2
        normal_force_w[b, 2] = rot[2, 0] * p0 + rot[2, 1] * p1 + rot[2, 2] * p2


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
    normal_sign=None,
    normal_force_out=None,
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
        normal_sign: optional (B,) in {-1, 0, +1}: a second force per foot from the same
            pass, the *normal probe*: RFT's force for a translation along -normal_sign x
            soil_normal without spin (+1 pressing into the soil, -1 pulling out, 0 none),
            i.e. the force this function gives with linvel_w = -normal_sign x
            soil_normal_w and angvel_w = 0 (capped alike), for a fraction of the cost.
            Written to normal_force_out ((B, 3) float64, required with it).

    Returns:
        force_w (B, 3) N and torque_w (B, 3) N m about ``pos_w``, world frame, exerted by the
        soil on the foot; depth_m (B,) the deepest face-centroid penetration along the soil
        normal (unclipped; 0 when nothing is below the surface).

    Packs the faces on every call; a caller with a fixed mesh packs once with
    :func:`pack_faces` and calls :func:`rft_foot_wrenches_packed`.
    """
    return rft_foot_wrenches_packed(
        pack_faces(centroid_b, normal_b, area_m2), pos_w, rotmat_w, linvel_w, angvel_w,
        soil_point_w, soil_normal_w, zeta_n_m3, params, force_out, torque_out, depth_out,
        normal_sign, normal_force_out,
    )


def rft_foot_wrenches_packed(
    faces: FacePack,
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
    normal_sign=None,
    normal_force_out=None,
):
    """:func:`rft_foot_wrenches` on faces packed by :func:`pack_faces` (same arguments and
    returns).

    Deterministic: each foot is summed by one thread in a fixed order, so the result does
    not depend on the number of numba threads.
    """
    if (faces.soa.shape != (7, CHUNK_FACES * len(faces.chunk_half_m))
            or faces.soa.dtype != np.float32):
        raise ValueError("faces must come from pack_faces")
    n_feet = np.shape(pos_w)[0]
    pos_w = _as_f64("pos_w", pos_w, (n_feet, 3))
    rotmat_w = _as_f64("rotmat_w", rotmat_w, (n_feet, 3, 3))
    linvel_w = _as_f64("linvel_w", linvel_w, (n_feet, 3))
    angvel_w = _as_f64("angvel_w", angvel_w, (n_feet, 3))
    soil_point_w = _as_f64("soil_point_w", soil_point_w, (n_feet, 3))
    soil_normal_w = _as_f64("soil_normal_w", soil_normal_w, (n_feet, 3))
    zeta_n_m3 = _as_f64("zeta_n_m3", np.broadcast_to(zeta_n_m3, (n_feet,)), (n_feet,))
    force_w = np.empty((n_feet, 3)) if force_out is None else force_out
    torque_w = np.empty((n_feet, 3)) if torque_out is None else torque_out
    depth_m = np.empty(n_feet) if depth_out is None else depth_out
    if normal_sign is None:
        normal_sign, normal_force_out = np.zeros(n_feet), np.empty((n_feet, 3))
    elif normal_force_out is None:
        raise ValueError("normal_sign needs normal_force_out")
    normal_sign = _as_f64("normal_sign", normal_sign, (n_feet,))
    _foot_wrenches(
        faces.soa,
        faces.chunk_centre_b,
        faces.chunk_half_m,
        pos_w,
        rotmat_w,
        linvel_w,
        angvel_w,
        soil_point_w,
        soil_normal_w,
        zeta_n_m3,
        float(params.soil_depth_m),
        float(params.max_force_n),
        float(params.leading_cos_min),
        normal_sign,
        force_w,
        torque_w,
        depth_m,
        normal_force_out,
    )
    return force_w, torque_w, depth_m


def compile_kernel(notify=None) -> bool:
    """Compile the kernel now unless this process already has (it is not cached on disk);
    ``notify(message)`` is called first when it has to. Returns whether it compiled."""
    if _foot_wrenches.signatures:
        return False
    if notify is not None:
        notify("compiling the RFT kernel (once per process; ~7 s on 2 cores)")
    faces = pack_faces(np.zeros((1, 3)), [[0.0, 0.0, -1.0]], [1.0])
    one = np.ones((1, 3))
    rft_foot_wrenches_packed(faces, one, np.eye(3)[None], one, one, np.zeros((1, 3)), one, [1.0])
    return True
