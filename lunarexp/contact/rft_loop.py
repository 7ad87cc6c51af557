"""The batched loop that every resistive-force kernel shares; a model supplies its per-face
stress and nothing else.

B feet (num_envs x 4, flattened) against one triangulated foot mesh of F faces, compiled
with numba. :func:`build_foot_kernel` writes the loop around a model's per-face functions
(Li's planar RFT in :mod:`lunarexp.contact.rft_kernel`, 3D-RFT in
:mod:`lunarexp.contact.rft3d_kernel`); :func:`call_foot_kernel` checks and converts the
arguments of either kernel.

A model's per-face functions are three ``njit(inline="always")`` functions of float32
scalars in the foot frame, for one face of area dA at depth d below the soil plane (unit
soil normal s out of the soil, unit outward face normal n, n_s = n . s, face velocity u).
The face's force is its stress per unit k times k = scale |s_z| min(d, soil depth) dA (0 out
of the soil), scale being the medium's (N/m^3):

- ``face_stress(lead_min, n0, n1, n2, u0, u1, u2, s0, s1, s2, n_s)``: (a0, a1, a2, leads),
  the stress per unit k (any finite vector where the face does not lead) and whether the
  face leads (at least n . u_hat > lead_min; its force is 0 otherwise).
- ``probe_setup(sign)``: a tuple of one foot's constants of the normal probe, sign in
  {-1, 0, +1} (the model's force for a translation along -sign s without spin).
- ``probe_force(k, probe, n0, n1, n2, s0, s1, s2, n_s)``: the probe's force on a face, k
  being 0 unless the face leads for the probe (-sign n_s > lead_min).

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
- The face loop is branch-free (selects) and runs in **float32**, so LLVM vectorises it 8
  faces wide; the model's per-face functions are inlined into it when numba builds the
  kernel (``inline="always"``), so the loop compiles as if written out by hand. Inputs,
  per-foot totals, the force cap and the outputs stay float64. Rounding: a foot's wrench
  agrees with a float64 evaluation to ~1e-7 of its force typically, and within the
  summation bound ~F x 6e-8 (4e-5 for 688 faces) always, far below the models' own error.
- Feet with no chunk in the soil cost a few dozen operations.

Deterministic: each foot is summed by one thread in a fixed order, so a kernel's result
does not depend on the number of numba threads.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba import njit, prange

CHUNK_FACES = 16

# float32 copies of the constants the face loop uses: a float64 scalar would promote the
# whole loop to float64 and halve its vector width.
_F32, _F64, _U64 = np.float32, np.float64, np.uint64
_Z = _F32(0.0)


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


@njit(inline="always")
def _bounding_radius_m(chunk_centre_b, chunk_half_m):
    """Radius about the foot origin of a ball holding every chunk box: a foot whose origin
    is higher than this above the soil has no face in it."""
    r_bound = 0.0
    for k in range(chunk_centre_b.shape[0]):
        cc, ch = chunk_centre_b[k], chunk_half_m[k]
        r_bound = max(
            r_bound,
            np.sqrt(
                (abs(cc[0]) + ch[0]) ** 2 + (abs(cc[1]) + ch[1]) ** 2 + (abs(cc[2]) + ch[2]) ** 2
            ),
        )
    return r_bound


@njit(inline="always")
def _into_foot_frame(rot, x_w):
    """x_b = R^T x_w in float32 (rot: body -> world)."""
    return (
        _F32(rot[0, 0] * x_w[0] + rot[1, 0] * x_w[1] + rot[2, 0] * x_w[2]),
        _F32(rot[0, 1] * x_w[0] + rot[1, 1] * x_w[1] + rot[2, 1] * x_w[2]),
        _F32(rot[0, 2] * x_w[0] + rot[1, 2] * x_w[1] + rot[2, 2] * x_w[2]),
    )


@njit(inline="always")
def _write_world(rot, x0, x1, x2, out_w):
    """out_w = R x_b (a (3,) row of an output)."""
    out_w[0] = rot[0, 0] * x0 + rot[0, 1] * x1 + rot[0, 2] * x2
    out_w[1] = rot[1, 0] * x0 + rot[1, 1] * x1 + rot[1, 2] * x2
    out_w[2] = rot[2, 0] * x0 + rot[2, 1] * x1 + rot[2, 2] * x2


@njit(inline="always")
def _wet_span(chunk_centre_b, chunk_half_m, height, s0, s1, s2):
    """(floor, lo, hi): the faces lo:hi of the chunks whose boxes reach into the soil, and
    a depth the deepest centroid is known to reach.

    A chunk's centroids lie in its box, so its deepest one is within +-reach of the box
    centre's depth; floor is the best lower bound over chunks."""
    n_chunks = chunk_centre_b.shape[0]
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
    lo = k_lo * CHUNK_FACES
    return floor, lo, max(k_hi * CHUNK_FACES, lo)


@njit(inline="always")
def _deepest_m(soa, chunk_centre_b, chunk_half_m, height, s0, s1, s2, floor):
    """Deepest face-centroid penetration, 0 when none is below the surface (the
    references' max(depth, 0) over faces), searched (scalar) only in the chunks that can
    beat ``floor``."""
    deepest = 0.0
    for k in range(chunk_centre_b.shape[0]):
        cc, ch = chunk_centre_b[k], chunk_half_m[k]
        reach = ch[0] * abs(s0) + ch[1] * abs(s1) + ch[2] * abs(s2)
        if -height - (cc[0] * s0 + cc[1] * s1 + cc[2] * s2) + reach < floor:
            continue
        for f in range(k * CHUNK_FACES, (k + 1) * CHUNK_FACES):
            depth = -height - (soa[0, f] * s0 + soa[1, f] * s1 + soa[2, f] * s2)
            deepest = max(deepest, depth)
    return deepest


@njit(inline="always")
def _cap_scale(x0, x1, x2, max_force_n):
    """Factor that brings a force down to the cap (1 below it): the references' scale."""
    magnitude = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    return max_force_n / magnitude if magnitude > max_force_n else 1.0


def _build_face_pass(face_stress, probe_force):
    """The face loop of :func:`build_foot_kernel` around a model's per-face functions: an
    inlined function of one foot's span of faces (the pack's rows sliced to it) and its
    per-foot values, returning the force, torque and probe sums in float32."""

    @njit(inline="always")
    def face_pass(
        kx,
        ky,
        kz,
        kn0,
        kn1,
        kn2,
        karea,
        neg_height,
        s,
        v,
        w,
        stress_scale,
        soil_depth,
        lead_min,
        sign,
        probe,
    ):
        s0, s1, s2 = s
        v0, v1, v2 = v
        w0, w1, w2 = w
        g0 = g1 = g2 = h0 = h1 = h2 = gn0 = gn1 = gn2 = _Z
        # An unsigned index: numba's negative-index fix-up is then absent, which LLVM may
        # fail to prove dead (it turned the loads into gathers in the 3D-RFT loop).
        for f in range(_U64(len(kx))):
            c0, c1, c2 = kx[f], ky[f], kz[f]
            n0, n1, n2 = kn0[f], kn1[f], kn2[f]
            depth = neg_height - (c0 * s0 + c1 * s1 + c2 * s2)  # references: depth
            u0 = v0 + w1 * c2 - w2 * c1  # face velocity v + w x c (references: v)
            u1 = v1 + w2 * c0 - w0 * c2
            u2 = v2 + w0 * c1 - w1 * c0
            n_s = n0 * s0 + n1 * s1 + n2 * s2
            a0, a1, a2, leads = face_stress(lead_min, n0, n1, n2, u0, u1, u2, s0, s1, s2, n_s)
            # The clipped depth times the area (references: k). Its area load stays after the
            # stress: LLVM's reassociation ranks loads by their place in the loop, and this
            # order is the one whose rounding the recorded runs have.
            k_depth = stress_scale * min(depth, soil_depth) * karea[f]
            k_depth = k_depth if depth > _Z else _Z
            kk = k_depth if leads else _Z
            e0, e1, e2 = kk * a0, kk * a1, kk * a2
            g0 += e0
            g1 += e1
            g2 += e2
            h0 += c1 * e2 - c2 * e1  # torque c x e about the foot origin (references: r x seg)
            h1 += c2 * e0 - c0 * e2
            h2 += c0 * e1 - c1 * e0
            kn = k_depth if -sign * n_s > lead_min else _Z  # sign 0: no face leads
            q0, q1, q2 = probe_force(kn, probe, n0, n1, n2, s0, s1, s2, n_s)
            gn0 += q0
            gn1 += q1
            gn2 += q2
        return g0, g1, g2, h0, h1, h2, gn0, gn1, gn2

    return face_pass


def build_foot_kernel(face_stress, probe_setup, probe_force):
    """The numba kernel of a granular model given by its per-face functions (the contract
    is in the module docstring); its arguments are those :func:`call_foot_kernel` passes.

    Not cached on disk: with "reassoc" (needed to vectorise the sums) a fresh compile and
    numba's cached object code summed in different orders (measured: 1e-5 N apart), so a
    run recorded by the process that compiled did not replay in the next one. Compiling in
    every process (~7 s) gives every process the same code.
    """
    face_pass = _build_face_pass(face_stress, probe_force)

    @njit(parallel=True, fastmath=True, error_model="numpy", cache=False)
    def foot_wrenches(
        soa,
        chunk_centre_b,
        chunk_half_m,
        pos_w,
        rotmat_w,
        linvel_w,
        angvel_w,
        soil_point_w,
        soil_normal_w,
        scale_n_m3,
        soil_depth_m,
        max_force_n,
        leading_cos_min,
        normal_sign,
        force_w,
        torque_w,
        depth_m,
        normal_force_w,
    ):
        fcx, fcy, fcz, fnx, fny, fnz = soa[0], soa[1], soa[2], soa[3], soa[4], soa[5]
        farea = soa[6]
        r_bound = _bounding_radius_m(chunk_centre_b, chunk_half_m)
        soil_depth, lead_min = _F32(soil_depth_m), _F32(leading_cos_min)
        for b in prange(pos_w.shape[0]):
            sw, rot = soil_normal_w[b], rotmat_w[b]
            height = (
                (pos_w[b, 0] - soil_point_w[b, 0]) * sw[0]
                + (pos_w[b, 1] - soil_point_w[b, 1]) * sw[1]
                + (pos_w[b, 2] - soil_point_w[b, 2]) * sw[2]
            )
            f0 = f1 = f2 = m0 = m1 = m2 = 0.0
            p0 = p1 = p2 = 0.0  # normal probe
            deepest = 0.0
            if height < r_bound:
                # Everything per face happens in the foot frame, x_b = R^T x_w, in float32:
                # the references turn the faces into the world instead.
                s = _into_foot_frame(rot, sw)
                s0, s1, s2 = s
                sign = _F32(normal_sign[b])
                floor, lo, hi = _wet_span(chunk_centre_b, chunk_half_m, height, s0, s1, s2)
                # One vectorised pass over the span of chunks that reach into the soil (for
                # a near-upright foot, a run of the lowest bands); faces above the soil in it
                # contribute exactly 0. Rows first, then the span: a row of the C-contiguous
                # pack is contiguous and so is its slice (soa[i, lo:hi] types as strided).
                g = face_pass(
                    fcx[lo:hi],
                    fcy[lo:hi],
                    fcz[lo:hi],
                    fnx[lo:hi],
                    fny[lo:hi],
                    fnz[lo:hi],
                    farea[lo:hi],
                    _F32(-height),
                    s,
                    _into_foot_frame(rot, linvel_w[b]),
                    _into_foot_frame(rot, angvel_w[b]),
                    _F32(scale_n_m3[b] * abs(sw[2])),  # the references' |s_z|
                    soil_depth,
                    lead_min,
                    sign,
                    probe_setup(sign),
                )
                deepest = _deepest_m(soa, chunk_centre_b, chunk_half_m, height, s0, s1, s2, floor)
                # The whole wrench scaled to the force cap (references: scale), in float64.
                f0, f1, f2 = _F64(g[0]), _F64(g[1]), _F64(g[2])
                m0, m1, m2 = _F64(g[3]), _F64(g[4]), _F64(g[5])
                p0, p1, p2 = _F64(g[6]), _F64(g[7]), _F64(g[8])
                scale = _cap_scale(f0, f1, f2, max_force_n)
                f0, f1, f2, m0, m1, m2 = (
                    scale * f0,
                    scale * f1,
                    scale * f2,
                    scale * m0,
                    scale * m1,
                    scale * m2,
                )
                scale = _cap_scale(p0, p1, p2, max_force_n)
                p0, p1, p2 = scale * p0, scale * p1, scale * p2
            # Back to the world frame: x_w = R x_b.
            _write_world(rot, f0, f1, f2, force_w[b])
            _write_world(rot, m0, m1, m2, torque_w[b])
            _write_world(rot, p0, p1, p2, normal_force_w[b])
            depth_m[b] = deepest

    return foot_wrenches


def set_kernel_threads(threads: int) -> None:
    """The foot kernels launched from the calling thread use ``threads`` numba threads (0 =
    every thread numba has, ``NUMBA_NUM_THREADS``: all cores unless set). Results do not
    depend on it: each foot is summed by one thread in a fixed order."""
    available = numba.config.NUMBA_NUM_THREADS
    wanted = available if threads <= 0 else min(int(threads), available)
    if numba.get_num_threads() != wanted:
        numba.set_num_threads(wanted)


def call_foot_kernel(
    kernel,
    faces: FacePack,
    pos_w,
    rotmat_w,
    linvel_w,
    angvel_w,
    soil_point_w,
    soil_normal_w,
    scale_name,
    scale_n_m3,
    params,
    force_out=None,
    torque_out=None,
    depth_out=None,
    normal_sign=None,
    normal_force_out=None,
):
    """Run a kernel of :func:`build_foot_kernel` on B feet: arguments checked and made
    float64 (``scale_name`` names the medium's scale in messages), optional outputs
    allocated; returns (force_w, torque_w, depth_m). Arguments, outputs and the normal
    probe as documented at ``rft_kernel.rft_foot_wrenches``."""
    if (
        faces.soa.shape != (7, CHUNK_FACES * len(faces.chunk_half_m))
        or faces.soa.dtype != np.float32
    ):
        raise ValueError("faces must come from pack_faces")
    n_feet = np.shape(pos_w)[0]
    pos_w = _as_f64("pos_w", pos_w, (n_feet, 3))
    rotmat_w = _as_f64("rotmat_w", rotmat_w, (n_feet, 3, 3))
    linvel_w = _as_f64("linvel_w", linvel_w, (n_feet, 3))
    angvel_w = _as_f64("angvel_w", angvel_w, (n_feet, 3))
    soil_point_w = _as_f64("soil_point_w", soil_point_w, (n_feet, 3))
    soil_normal_w = _as_f64("soil_normal_w", soil_normal_w, (n_feet, 3))
    scale_n_m3 = _as_f64(scale_name, np.broadcast_to(scale_n_m3, (n_feet,)), (n_feet,))
    force_w = np.empty((n_feet, 3)) if force_out is None else force_out
    torque_w = np.empty((n_feet, 3)) if torque_out is None else torque_out
    depth_m = np.empty(n_feet) if depth_out is None else depth_out
    if normal_sign is None:
        normal_sign, normal_force_out = np.zeros(n_feet), np.empty((n_feet, 3))
    elif normal_force_out is None:
        raise ValueError("normal_sign needs normal_force_out")
    normal_sign = _as_f64("normal_sign", normal_sign, (n_feet,))
    kernel(
        faces.soa,
        faces.chunk_centre_b,
        faces.chunk_half_m,
        pos_w,
        rotmat_w,
        linvel_w,
        angvel_w,
        soil_point_w,
        soil_normal_w,
        scale_n_m3,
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


def compile_foot_kernel(kernel, call, what: str, notify=None) -> bool:
    """Compile ``kernel`` now by one ``call(faces, pos_w, rotmat_w, linvel_w, angvel_w,
    soil_point_w, soil_normal_w, scale)`` on a one-face foot, unless this process already
    has (it is not cached on disk); ``notify(message)`` is called first when it has to,
    naming ``what``. Returns whether it compiled."""
    if kernel.signatures:
        return False
    if notify is not None:
        notify(f"compiling the {what} kernel (once per process; ~7 s on 2 cores)")
    faces = pack_faces(np.zeros((1, 3)), [[0.0, 0.0, -1.0]], [1.0])
    one = np.ones((1, 3))
    call(faces, one, np.eye(3)[None], one, one, np.zeros((1, 3)), one, [1.0])
    return True
