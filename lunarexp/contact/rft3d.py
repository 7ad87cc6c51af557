"""Granular contact by three-dimensional RFT (3D-RFT), Agarwal, Goldman & Kamrin, PNAS 2023.

The second granular model beside Li's planar RFT (:mod:`lunarexp.contact.rft`): the same
foot mesh, soil surface, slope handling, depth clip, force cap, leading-face rule and rest
state; a different per-face stress, which sees the whole 3D motion of each face instead of
its projection on one vertical plane. World frame, z up, SI units. The full derivation,
what reduces to what and the checks are in docs/rft3d.md.

**Stress.** A face below the soil surface that leads (outward normal n, unit velocity v,
n . v > ``leading_cos_min``) gets the stress xi_n x alpha x depth, alpha the generic
response of the medium to a surface element with that orientation and motion, xi_n (N/m^3)
the medium's scale. Depth, its gravity scaling |s . e_z| on slopes and the clip at the layer
depth are those of the planar model; s is the unit soil normal (out of the soil), playing
the vertical ``z`` of the paper.

**Element and invariants.** The fit describes a plate element, whatever side of it leads:
it uses the element normal that faces into the soil, n' = n if n . s <= 0 else -n (an
exactly vertical face keeps its outward normal: the paper's frame at beta = 90 deg, see
docs/rft3d.md). The only scalars alpha may depend on are the three invariants of (n', v, s):

    x1 = -v . s = sin(gamma)       gamma: angle of the motion below the surface plane
    x2 = -n' . s = cos(beta)       beta in [0, pi/2]: tilt of the element from horizontal
    x3 = n' . v                    > 0 if the soil-facing side leads, < 0 if the other does

and, by frame indifference, the response is a combination of the three vectors with scalar
coefficients:

    alpha = f1(x) n' + f2(x) v - f3(x) s,

each f_k a complete cubic polynomial in (x1, x2, x3) (20 monomials, :data:`MONOMIALS`)
with the paper's fitted coefficients (:data:`C1`, :data:`C2`, :data:`C3`). In the local
frame r = horizontal direction of motion, theta = s x r, z = s, with n' = (sin b cos p,
sin b sin p, -cos b) and v = (cos g, 0, -sin g):

    alpha_r = f1 sin b cos p + f2 cos g,   alpha_theta = f1 sin b sin p,
    alpha_z = -f1 cos b - f2 sin g - f3,

so x3 = cos p cos g sin b + sin g cos b (:func:`generic_alpha3d`). The vector form needs no
frame, so motion along the normal or a horizontal face have no special cases (the kernel
uses it; :func:`rft3d_foot_wrenches_numpy` the angle form, as an independent check).

**What reduces to what.** When n and v lie in one vertical plane (p = 0 or pi) alpha_theta
= 0 and the stress lies in that plane: alpha_r(b, g), alpha_z(b, g) is a planar RFT of the
same kind as Li's generic (beta, gamma) fit, fitted to other data (docs/rft3d.md gives the
agreement: normalised by the vertical-intrusion value they differ by 0.1 to 0.2 of it, most
in the horizontal drag of a vertical plate). Out of that plane 3D-RFT gives a side force
f1 sin b sin p, which the planar model drops by construction.

**Scale.** xi_n = rho g (894 mu^3 - 386 mu^2 + 89 mu) N/m^3, rho the bulk density (kg/m^3),
g the gravity (m/s^2), mu = tan(friction angle) of the medium (:func:`xi_n_n_m3`; the
preset's derivation is in conf/contact/rft3d.yaml). For a horizontal plate pushed straight
down alpha_z = 0.87574, so the vertical-intrusion stress per unit depth is 0.876 xi_n (the
planar model's zeta).

**Left out.** The paper's limit on the tangential stress by the intruder's surface
friction (:func:`cap_by_surface_friction`) is not applied in the kernel: the foot is taken as
rough, that limit at or above the medium's own friction. No sign corrections are applied to
the fitted stress: on leading elements the fit dissipates (alpha . v <= 0) to within 0.005
of the vertical-intrusion value at the few near-grazing orientations where it does not
(tests/contact/test_rft3d.py).

**Coefficients.** :data:`C1`-:data:`C3` are the paper's supplementary Table S3. The two
entries in which public transcriptions disagree were settled against a full-precision fit
vector published with one implementation; the whole table reproduces the published
single-plate cases (tests/contact/test_rft3d_published.py). A horizontal plate pushed
straight down gets alpha_z = 0.87574, minus the sum of the 60 coefficients (provenance:
docs/rft3d.md, "Where the coefficients come from").
"""

from __future__ import annotations

import numpy as np

from lunarexp.contact.rft import foot_wrenches_numpy
from lunarexp.contact.rft3d_kernel import C1, C2, C3, MONOMIALS, rft3d_foot_wrenches
from lunarexp.contact.rft_kernel import RFTParams

__all__ = [
    "C1",
    "C2",
    "C3",
    "MONOMIALS",
    "RFTParams",
    "cap_by_surface_friction",
    "fitted_f",
    "generic_alpha3d",
    "rft3d_foot_wrenches",
    "rft3d_foot_wrenches_numpy",
    "xi_n_from_mu_n_m3",
    "xi_n_n_m3",
]


def xi_n_n_m3(density_kg_m3: float, gravity_m_s2: float, friction_angle_deg: float) -> float:
    """The paper's media scale xi_n = rho g (894 mu^3 - 386 mu^2 + 89 mu), N/m^3, with
    mu = tan(friction angle)."""
    return xi_n_from_mu_n_m3(density_kg_m3, gravity_m_s2, np.tan(np.deg2rad(friction_angle_deg)))


def xi_n_from_mu_n_m3(density_kg_m3: float, gravity_m_s2: float, mu_internal: float) -> float:
    """xi_n (N/m^3) from the medium's internal friction coefficient mu itself (the paper
    fits the relation for mu in [0, 0.9])."""
    mu = float(mu_internal)
    return float(density_kg_m3 * gravity_m_s2 * (894.0 * mu**3 - 386.0 * mu**2 + 89.0 * mu))


def cap_by_surface_friction(force, normal, mu_surface: float):
    """The paper's limit on the tangential part of a face's force, (..., 3), by the
    intruder's surface friction: the part along the face's unit ``normal`` kept, the part
    across it scaled to at most ``mu_surface`` times it. Not used by the kernel (a rough
    foot); a reference for the published single-face cases."""
    force, normal = np.asarray(force, float), np.asarray(normal, float)
    f_n = np.sum(force * normal, axis=-1, keepdims=True) * normal
    f_t = force - f_n
    t_len = np.linalg.norm(f_t, axis=-1, keepdims=True)
    limit = mu_surface * np.linalg.norm(f_n, axis=-1, keepdims=True)
    scale = np.where(t_len > limit, limit / np.where(t_len > 0.0, t_len, 1.0), 1.0)
    return f_n + scale * f_t


def fitted_f(x1, x2, x3):
    """(f1, f2, f3) at the invariants (x1, x2, x3) (see the module docstring); numpy
    broadcasting."""
    x1, x2, x3 = (np.asarray(a, dtype=np.float64) for a in (x1, x2, x3))
    terms = np.stack(
        np.broadcast_arrays(*(x1**i * x2**j * x3**k for i, j, k in MONOMIALS)), axis=-1
    )
    return terms @ C1, terms @ C2, terms @ C3


def generic_alpha3d(beta, gamma, psi):
    """(alpha_r, alpha_theta, alpha_z) of the generic 3D-RFT response (xi_n = 1) in the local
    frame r (horizontal direction of motion), theta = z x r, z (soil normal).

    beta in [0, pi/2]: tilt of the soil-facing element normal n' from straight down; psi:
    azimuth of its horizontal part from r; gamma in [-pi/2, pi/2]: angle of the motion below
    the horizontal (+pi/2 straight down). Radians, numpy broadcasting.
    """
    beta, gamma, psi = (np.asarray(a, dtype=np.float64) for a in (beta, gamma, psi))
    sb, cb, sg, cg = np.sin(beta), np.cos(beta), np.sin(gamma), np.cos(gamma)
    f1, f2, f3 = fitted_f(sg, cb, np.cos(psi) * cg * sb + sg * cb)
    return f1 * sb * np.cos(psi) + f2 * cg, f1 * sb * np.sin(psi), -f1 * cb - f2 * sg - f3


def _unit_stress3d_numpy(n, u, s, leading_cos_min):
    """Generic stress (xi_n = 1) on faces with outward normals n, unit velocities u over soil
    normals s, (..., 3), from the angles in the local frame."""
    dot = lambda a, b: np.sum(a * b, axis=-1)  # noqa: E731
    # n', the soil-facing normal; an exactly vertical face keeps its outward normal.
    into = np.where((dot(n, s) <= 0.0)[..., None], n, -n)
    u_s = dot(u, s)
    t = u - u_s[..., None] * s
    t_len = np.linalg.norm(t, axis=-1)
    q = into - dot(into, s)[..., None] * s
    q_len = np.linalg.norm(q, axis=-1)
    e_x = np.where(np.abs(s[..., :1]) < 0.9, np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]))
    te = e_x - dot(e_x, s)[..., None] * s
    # r: horizontal direction of motion, else of the element normal, else any (then
    # sin beta = 0 and cos gamma = 0: r does not enter alpha).
    use_t = t_len > 1e-9
    use_q = ~use_t & (q_len > 1e-9)
    r = np.where(
        use_t[..., None],
        t / np.where(use_t, t_len, 1.0)[..., None],
        np.where(
            use_q[..., None],
            q / np.where(use_q, q_len, 1.0)[..., None],
            te / np.linalg.norm(te, axis=-1, keepdims=True),
        ),
    )
    theta = np.cross(s, r)
    n_r, n_t, n_z = dot(into, r), dot(into, theta), dot(into, s)
    beta = np.arctan2(np.hypot(n_r, n_t), -n_z)
    psi = np.arctan2(n_t, n_r)
    gamma = np.arctan2(-u_s, dot(u, r))
    a_r, a_t, a_z = generic_alpha3d(beta, gamma, psi)
    stress = a_r[..., None] * r + a_t[..., None] * theta + a_z[..., None] * s
    return np.where((dot(n, u) > leading_cos_min)[..., None], stress, 0.0)


def rft3d_foot_wrenches_numpy(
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
):
    """Vectorised numpy implementation of :func:`rft3d_foot_wrenches` (same arguments and
    returns), written independently with explicit angles and :func:`generic_alpha3d`: a
    reference for tests."""
    return foot_wrenches_numpy(
        _unit_stress3d_numpy,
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
        params,
    )
