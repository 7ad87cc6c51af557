"""Batched 3D-RFT foot wrenches, compiled with numba: 3D-RFT's per-face stress in the
shared loop of :mod:`lunarexp.contact.rft_loop`.

The 3D-RFT twin of :mod:`lunarexp.contact.rft_kernel`: the same arguments, outputs, frames,
face packing, chunk span, depth clip, force cap, deepest-centroid search and normal probe,
which are the loop's; only the per-face stress differs (the model and its conventions are
in :mod:`lunarexp.contact.rft3d`). The stress uses the frame-free vector form
alpha = f1 n' + f2 v - f3 s, with the three cubic polynomials evaluated on 19 shared
monomials, so there are no angles, no local frame and no branches but selects. Rounding: as
for the planar kernel, within the summation bound ~F x 6e-8 of a foot's force.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from lunarexp.contact.rft_kernel import RFTParams
from lunarexp.contact.rft_loop import (
    FacePack,
    build_foot_kernel,
    call_foot_kernel,
    compile_foot_kernel,
    pack_faces,
)

MONOMIALS = (
    (0, 0, 0),
    (1, 0, 0),
    (0, 1, 0),
    (0, 0, 1),
    (2, 0, 0),
    (0, 2, 0),
    (0, 0, 2),
    (1, 1, 0),
    (0, 1, 1),
    (1, 0, 1),
    (3, 0, 0),
    (0, 3, 0),
    (0, 0, 3),
    (1, 2, 0),
    (2, 1, 0),
    (0, 1, 2),
    (0, 2, 1),
    (2, 0, 1),
    (1, 0, 2),
    (1, 1, 1),
)
"""Exponents (i, j, k) of the monomials x1^i x2^j x3^k of the fitted cubics, in the order of
the coefficient arrays."""

# Fitted coefficients of f1, f2, f3 on MONOMIALS (provenance: lunarexp.contact.rft3d).
C1 = np.array(
    [
        0.00212,
        -0.02320,
        -0.20890,
        -0.43083,
        -0.00259,
        0.48872,
        -0.00415,
        0.07204,
        -0.02750,
        -0.08772,
        0.01992,
        -0.45961,
        0.40799,
        -0.10107,
        -0.06576,
        0.05664,
        -0.09269,
        0.01892,
        0.01033,
        0.15120,
    ]
)
C2 = np.array(
    [
        -0.06796,
        -0.10941,
        0.04725,
        -0.06914,
        -0.05835,
        -0.65880,
        -0.11985,
        -0.25739,
        -0.26834,
        0.02692,
        -0.00736,
        0.63758,
        0.08997,
        0.21069,
        0.04748,
        0.20406,
        0.18519,
        0.04934,
        0.13527,
        -0.33207,
    ]
)
C3 = np.array(
    [
        -0.02634,
        -0.03436,
        0.45256,
        0.00835,
        0.02553,
        -1.31290,
        -0.05532,
        0.06790,
        -0.16404,
        0.02287,
        0.02927,
        0.95406,
        -0.00131,
        -0.11028,
        0.01487,
        -0.02730,
        0.10911,
        -0.04097,
        0.07881,
        -0.27519,
    ]
)

_COEFFS_F32 = np.ascontiguousarray(np.stack([C1, C2, C3]), dtype=np.float32)


def _probe_cubics() -> np.ndarray:
    """(2, 2, 4) float32: for the normal probe's sign +1 (row 0) and -1 (row 1), power
    coefficients in u of f1 and of sign f2 + f3 along x = (sign, u, sign u).

    A translation along -sign x s: v = -sign s, so x1 = sign, and a leading face has
    n' = sign n, x2 = u = -sign n . s, x3 = n' . v = sign u; the stress is then
    sign f1 n - (sign f2 + f3) s, each f a cubic in u (sign^2 = 1), found here exactly by
    interpolation at four points."""
    nodes = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])
    out = np.zeros((2, 2, 4))
    for row, sign in enumerate((1.0, -1.0)):
        terms = np.stack([sign**i * nodes**j * (sign * nodes) ** k for i, j, k in MONOMIALS], -1)
        f1, f2, f3 = terms @ C1, terms @ C2, terms @ C3
        out[row, 0] = np.polynomial.polynomial.polyfit(nodes, f1, 3)
        out[row, 1] = np.polynomial.polynomial.polyfit(nodes, sign * f2 + f3, 3)
    return np.ascontiguousarray(out, dtype=np.float32)


_PROBE_F32 = _probe_cubics()

_F32 = np.float32
_Z, _ONE, _TINY2 = _F32(0.0), _F32(1.0), _F32(1e-36)


@njit(inline="always")
def _cubic(row, x1, x2, x3):
    """Fitted cubic ``row`` (0, 1, 2: f1, f2, f3) at (x1, x2, x3), on MONOMIALS (reference:
    fitted_f in generic_alpha3d). The three calls of one face share their monomials once
    inlined."""
    cf = _COEFFS_F32
    x11, x22, x33 = x1 * x1, x2 * x2, x3 * x3
    x12, x23, x13 = x1 * x2, x2 * x3, x1 * x3
    return (
        cf[row, 0]
        + cf[row, 1] * x1
        + cf[row, 2] * x2
        + cf[row, 3] * x3
        + cf[row, 4] * x11
        + cf[row, 5] * x22
        + cf[row, 6] * x33
        + cf[row, 7] * x12
        + cf[row, 8] * x23
        + cf[row, 9] * x13
        + cf[row, 10] * (x11 * x1)
        + cf[row, 11] * (x22 * x2)
        + cf[row, 12] * (x33 * x3)
        + cf[row, 13] * (x12 * x2)
        + cf[row, 14] * (x12 * x1)
        + cf[row, 15] * (x23 * x3)
        + cf[row, 16] * (x23 * x2)
        + cf[row, 17] * (x13 * x1)
        + cf[row, 18] * (x13 * x3)
        + cf[row, 19] * (x12 * x3)
    )


@njit(inline="always")
def _face_stress(lead_min, n0, n1, n2, u0, u1, u2, s0, s1, s2, n_s):
    """3D-RFT's stress per unit k on one face, f1 n' + f2 v_hat - f3 s, and whether it
    leads (the loop's ``face_stress``; reference: the angle form of the same vector)."""
    speed2 = u0 * u0 + u1 * u1 + u2 * u2
    inv_speed = _ONE / np.sqrt(max(speed2, _TINY2))
    n_u = n0 * u0 + n1 * u1 + n2 * u2
    # The soil-facing element normal n' = side n (reference: "into"); an exactly vertical
    # face keeps its own outward normal (docs/rft3d.md, "Vertical elements").
    side = _ONE if n_s <= _Z else -_ONE
    x1 = -(u0 * s0 + u1 * s1 + u2 * s2) * inv_speed
    x2 = -side * n_s
    x3 = side * n_u * inv_speed
    on_n = _cubic(0, x1, x2, x3) * side
    on_v = _cubic(1, x1, x2, x3) * inv_speed
    on_s = _cubic(2, x1, x2, x3)
    # Leading, moving faces only.
    speed = speed2 * inv_speed
    leads = (n_u > lead_min * speed) & (speed > _Z)
    return (
        on_n * n0 + on_v * u0 - on_s * s0,
        on_n * n1 + on_v * u1 - on_s * s1,
        on_n * n2 + on_v * u2 - on_s * s2,
        leads,
    )


@njit(inline="always")
def _probe_setup(sign):
    """The normal probe's sign and the power coefficients of :func:`_probe_cubics` for it
    (sign 0 has no leading face: either row will do)."""
    row = 0 if sign >= _Z else 1
    pa, pq = _PROBE_F32[row, 0], _PROBE_F32[row, 1]
    return sign, pa[0], pa[1], pa[2], pa[3], pq[0], pq[1], pq[2], pq[3]


@njit(inline="always")
def _probe_force(kn, probe, n0, n1, n2, s0, s1, s2, n_s):
    """The normal probe's force on a face (k = kn): u = -sign n_s on its leading faces,
    sign f1(u) n - (sign f2 + f3)(u) s (see _probe_cubics)."""
    sign, pa0, pa1, pa2, pa3, pq0, pq1, pq2, pq3 = probe
    un = -sign * n_s
    pn = kn * sign * (pa0 + un * (pa1 + un * (pa2 + un * pa3)))
    ps = kn * (pq0 + un * (pq1 + un * (pq2 + un * pq3)))
    return pn * n0 - ps * s0, pn * n1 - ps * s1, pn * n2 - ps * s2


_foot_wrenches3d = build_foot_kernel(_face_stress, _probe_setup, _probe_force)


def rft3d_foot_wrenches(
    centroid_b,
    normal_b,
    area_m2,
    pos_w,
    rotmat_w,
    linvel_w,
    angvel_w,
    soil_point_w,
    soil_normal_w,
    xi_n_n_m3,
    params: RFTParams = RFTParams(),
    force_out=None,
    torque_out=None,
    depth_out=None,
    normal_sign=None,
    normal_force_out=None,
):
    """3D-RFT force and torque on B identical mesh feet over locally planar soil.

    Arguments, returns and the normal probe exactly as
    :func:`lunarexp.contact.rft_kernel.rft_foot_wrenches`, with ``xi_n_n_m3`` (B,), the
    medium's 3D-RFT scale (N/m^3), in place of zeta. Packs the faces on every call; a caller
    with a fixed mesh packs once and calls :func:`rft3d_foot_wrenches_packed`.
    """
    return rft3d_foot_wrenches_packed(
        pack_faces(centroid_b, normal_b, area_m2),
        pos_w,
        rotmat_w,
        linvel_w,
        angvel_w,
        soil_point_w,
        soil_normal_w,
        xi_n_n_m3,
        params,
        force_out,
        torque_out,
        depth_out,
        normal_sign,
        normal_force_out,
    )


def rft3d_foot_wrenches_packed(
    faces: FacePack,
    pos_w,
    rotmat_w,
    linvel_w,
    angvel_w,
    soil_point_w,
    soil_normal_w,
    xi_n_n_m3,
    params: RFTParams = RFTParams(),
    force_out=None,
    torque_out=None,
    depth_out=None,
    normal_sign=None,
    normal_force_out=None,
):
    """:func:`rft3d_foot_wrenches` on faces packed by ``pack_faces`` (deterministic: one
    thread sums each foot in a fixed order)."""
    return call_foot_kernel(
        _foot_wrenches3d,
        faces,
        pos_w,
        rotmat_w,
        linvel_w,
        angvel_w,
        soil_point_w,
        soil_normal_w,
        "xi_n_n_m3",
        xi_n_n_m3,
        params,
        force_out,
        torque_out,
        depth_out,
        normal_sign,
        normal_force_out,
    )


def compile_kernel3d(notify=None) -> bool:
    """Compile the 3D-RFT kernel now unless this process already has; ``notify(message)``
    is called first when it has to. Returns whether it compiled."""
    return compile_foot_kernel(_foot_wrenches3d, rft3d_foot_wrenches_packed, "3D-RFT", notify)
