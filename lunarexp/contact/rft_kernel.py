"""Batched resistive-force-theory (RFT) foot wrenches, compiled with numba: Li's planar
model in the shared loop of :mod:`lunarexp.contact.rft_loop`.

This is the per-substep hot path of the soft-contact environments. The model and its
conventions are documented in :mod:`lunarexp.contact.rft`; this module only implements Li's
per-face stress and the normal probe, in the foot frame in float32: no trig (cos/sin of
2 beta and gamma come from dot products) and no branches but selects. Frames, units, the
face packing, the rounding and what makes it fast are the loop's (its module docstring).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from lunarexp.contact.rft_loop import (
    CHUNK_FACES,
    FacePack,
    build_foot_kernel,
    call_foot_kernel,
    compile_foot_kernel,
    pack_faces,
)

__all__ = [
    "A00",
    "A10",
    "B01",
    "B11",
    "BM11",
    "C01",
    "C11",
    "CHUNK_FACES",
    "CM11",
    "D10",
    "FacePack",
    "RFTParams",
    "compile_kernel",
    "pack_faces",
    "rft_foot_wrenches",
    "rft_foot_wrenches_packed",
]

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


# float32 copies of the constants the face loop uses: a float64 scalar would promote the
# whole loop to float64 and halve its vector width.
_F32 = np.float32
_Z, _ONE, _TWO, _TINY2 = _F32(0.0), _F32(1.0), _F32(2.0), _F32(1e-36)
_EPS2 = _F32(_TANGENT_EPS * _TANGENT_EPS)
_A00, _A10, _B01, _B11, _BM11 = _F32(A00), _F32(A10), _F32(B01), _F32(B11), _F32(BM11)
_C01, _C11, _CM11, _D10 = _F32(C01), _F32(C11), _F32(CM11), _F32(D10)


@njit(inline="always")
def _face_stress(lead_min, n0, n1, n2, u0, u1, u2, s0, s1, s2, n_s):
    """Li's stress per unit k on one face, (alpha_z s - alpha_x x_hat) |n_xz|, and whether
    it leads (the loop's ``face_stress``); the reference builds the same segment frame in
    ``_unit_stress_numpy`` with atan2 angles."""
    # Face velocity split along the soil normal and in its plane.
    u_s = u0 * s0 + u1 * s1 + u2 * s2
    t0 = u0 - u_s * s0
    t1 = u1 - u_s * s1
    t2 = u2 - u_s * s2
    tt = t0 * t0 + t1 * t1 + t2 * t2
    speed2 = tt + u_s * u_s
    inv_speed = _ONE / np.sqrt(max(speed2, _TINY2))
    speed = speed2 * inv_speed
    n_u = n0 * u0 + n1 * u1 + n2 * u2
    q0 = n0 - n_s * s0  # in-soil-plane part of the face normal, |q|^2 = 1 - n_s^2
    q1 = n1 - n_s * s1
    q2 = n2 - n_s * s2
    qq = max(_ONE - n_s * n_s, _Z)
    # Segment x axis (unnormalised): tangential motion t, else the normal's part q.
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
    alpha_z = (
        r * (_A00 + _B01 * sin_g)
        + rc * (_A10 + (_B11 + _BM11) * sin_g)
        + rs * cos_g * (_B11 - _BM11)
    )
    alpha_x = cos_g * (_C01 * r + (_C11 + _CM11) * rc) + rs * (_D10 + (_CM11 - _C11) * sin_g)
    # Leading, moving faces only (reference: leading_cos_min in _unit_stress_numpy,
    # "moving").
    leads = (n_u > lead_min * speed) & (speed > _Z) & (r2 > _EPS2)
    drag = alpha_x * inv_x
    return (alpha_z * s0 - drag * x0, alpha_z * s1 - drag * x1, alpha_z * s2 - drag * x2, leads)


@njit(inline="always")
def _probe_setup(sign):
    """Normal probe, a unit translation u = -sign x s without spin. In the plane of s and a
    face normal n: x = q / |q|, cos_g = 0, sin_g = sign, |n_xz| = 1, cos 2 beta = 2 n_s^2 - 1,
    so Li's stress is alpha_z s + 2 n_s (D10 + sign (C-11 - C11)) q with alpha_z = A00 +
    sign B01 + (A10 + sign (B11 + B-11)) cos 2 beta. Returns those three sign-dependent
    coefficients."""
    return (_A00 + sign * _B01, _A10 + sign * (_B11 + _BM11), _TWO * (_D10 + sign * (_CM11 - _C11)))


@njit(inline="always")
def _probe_force(kn, probe, n0, n1, n2, s0, s1, s2, n_s):
    """The normal probe's force on a face (k = kn), from :func:`_probe_setup`'s terms."""
    nz0, nz2, nxc = probe
    lift_n = kn * (nz0 + nz2 * (_TWO * n_s * n_s - _ONE))
    side_n = kn * nxc * n_s
    return (
        lift_n * s0 + side_n * (n0 - n_s * s0),
        lift_n * s1 + side_n * (n1 - n_s * s1),
        lift_n * s2 + side_n * (n2 - n_s * s2),
    )


_foot_wrenches = build_foot_kernel(_face_stress, _probe_setup, _probe_force)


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
            The surface is taken as the plane through that point (see
            :mod:`lunarexp.contact.rft_loop`).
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
        pack_faces(centroid_b, normal_b, area_m2),
        pos_w,
        rotmat_w,
        linvel_w,
        angvel_w,
        soil_point_w,
        soil_normal_w,
        zeta_n_m3,
        params,
        force_out,
        torque_out,
        depth_out,
        normal_sign,
        normal_force_out,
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
    return call_foot_kernel(
        _foot_wrenches,
        faces,
        pos_w,
        rotmat_w,
        linvel_w,
        angvel_w,
        soil_point_w,
        soil_normal_w,
        "zeta_n_m3",
        zeta_n_m3,
        params,
        force_out,
        torque_out,
        depth_out,
        normal_sign,
        normal_force_out,
    )


def compile_kernel(notify=None) -> bool:
    """Compile the kernel now unless this process already has (it is not cached on disk);
    ``notify(message)`` is called first when it has to. Returns whether it compiled."""
    return compile_foot_kernel(_foot_wrenches, rft_foot_wrenches_packed, "RFT", notify)
