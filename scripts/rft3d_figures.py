"""Prints every derived 3D-RFT figure that docs/rft3d.md, docs/rft.md and the rft3d /
soft_agarwal presets quote, from the coefficient table in lunarexp/contact/rft3d_kernel.py:
the straight-down factor, the comparison with Li's fit, the hemisphere foot's lift and drag
against Li's model, the cap integral and its resting depths, the vertical-plate table.
    .venv/bin/python scripts/rft3d_figures.py
"""

import numpy as np

from lunarexp.contact.foot_mesh import mesh_faces
from lunarexp.contact.rft import _unit_stress_numpy, hemisphere_foot, rft_foot_wrenches
from lunarexp.contact.rft3d import (
    RFTParams,
    _unit_stress3d_numpy,
    fitted_f,
    generic_alpha3d,
    rft3d_foot_wrenches,
    xi_n_n_m3,
)
from lunarexp.contact.rft3d_kernel import C1, C2, C3

R_M = 0.03
FACES = mesh_faces(hemisphere_foot(R_M))
UP = np.array([[0.0, 0.0, 1.0]])
S = np.array([0.0, 0.0, 1.0])
A_DOWN = -(C1.sum() + C2.sum() + C3.sum())
WEIGHT_N = 13.5 * 1.62 / 4  # one foot's share of the robot's lunar weight


def foot_force(kernel, scale, depth_m, velocity):
    """Force (N) on the upright hemisphere with its lowest point depth_m deep."""
    return kernel(
        *FACES,
        np.array([[0.0, 0.0, R_M - depth_m]]),
        np.eye(3)[None],
        np.array([velocity], float),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        UP,
        np.array([scale]),
        RFTParams(max_force_n=np.inf),
    )[0][0]


def vertical_stress(u):
    """alpha_z on a dome face at polar angle t (u = cos t) pushed straight down."""
    f1, f2, f3 = fitted_f(1.0, u, u)
    return -(u * f1 + f2 + f3)


def cap_lift_n(xi, depth_m):
    """xi 2 pi R^2 int_{u0}^1 (d - R + R u) alpha_z(u) du, exact by Gauss-Legendre."""
    u0 = max(1.0 - depth_m / R_M, 0.0)
    x, w = np.polynomial.legendre.leggauss(12)
    u = u0 + (1.0 - u0) * (x + 1.0) / 2.0
    return (
        xi
        * 2
        * np.pi
        * R_M**2
        * (1.0 - u0)
        / 2.0
        * np.sum(w * (depth_m - R_M + R_M * u) * vertical_stress(u))
    )


def depth_for(xi, force_n):
    """Depth (m) at which the cap integral carries force_n, by bisection."""
    lo, hi = 0.0, 0.5
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cap_lift_n(xi, mid) < force_n else (lo, mid)
    return 0.5 * (lo + hi)


def main():
    """Print the figures, section by section of docs/rft3d.md."""
    print(f"straight-down plate factor A = {A_DOWN:.5f}")
    xi = xi_n_n_m3(1500.0, 1.62, 37.5)
    print(
        f"rft3d preset xi_n = {xi:.4e} N/m^3; soft_agarwal zeta = A xi = {A_DOWN * xi:.4e}"
        f" (35 deg: {A_DOWN * xi_n_n_m3(1500, 1.62, 35):.3e}, "
        f"40 deg: {A_DOWN * xi_n_n_m3(1500, 1.62, 40):.3e})"
    )

    print("\nLi's hand-checked entries, 3D-RFT / A (drag, lift):")
    for b, g in ((0, 90), (0, -90), (90, 0), (45, 0), (-45, 0)):
        a_r, _, a_z = generic_alpha3d(np.deg2rad(abs(b)), np.deg2rad(g), 0.0 if b >= 0 else np.pi)
        print(f"  ({b}, {g}): {-float(a_r) / A_DOWN:.3f}, {float(a_z) / A_DOWN:.3f}")

    diffs, mags, angles = [], [], []
    for b in np.linspace(-np.pi, np.pi, 37):
        for g in np.linspace(-np.pi, np.pi, 37):
            n = np.array([np.sin(b), 0.0, -np.cos(b)])
            v = np.array([np.cos(g), 0.0, -np.sin(g)])
            if n @ v <= 1e-3:
                continue
            a3 = _unit_stress3d_numpy(n, v, S, 1e-6) / A_DOWN
            li = _unit_stress_numpy(n, v, S, 1e-6)
            diffs.append(np.linalg.norm(a3 - li))
            mags.append(np.linalg.norm(a3))
            cos = a3 @ li / max(np.linalg.norm(a3) * np.linalg.norm(li), 1e-12)
            angles.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    diffs = np.array(diffs)
    print(
        f"\nin plane vs Li: rms {np.sqrt(np.mean(diffs**2)):.3f}, "
        f"p90 {np.percentile(diffs, 90):.3f}, max {diffs.max():.3f}, "
        f"rms stress {np.sqrt(np.mean(np.square(mags))):.3f}, "
        f"median angle {np.median(angles):.1f} deg"
    )

    print("\nhemisphere at equal vertical-intrusion scale (xi = 1/A against zeta = 1):")
    for d in (0.010, 0.020, 0.030):
        lift3 = foot_force(rft3d_foot_wrenches, 1 / A_DOWN, d, [0, 0, -0.1])[2]
        lift1 = foot_force(rft_foot_wrenches, 1.0, d, [0, 0, -0.1])[2]
        drag3 = foot_force(rft3d_foot_wrenches, 1 / A_DOWN, d, [0.1, 0, 0])
        drag1 = foot_force(rft_foot_wrenches, 1.0, d, [0.1, 0, 0])
        print(
            f"  {d * 1e3:.0f} mm: lift {lift3 / lift1:.3f} x Li, drag {drag3[0] / drag1[0]:.3f}"
            f" x Li, lift while dragged {drag3[2] / drag1[2]:.3f} x Li"
        )

    u = np.linspace(0.0, 1.0, 9)
    coeffs = np.polynomial.polynomial.polyfit(u, vertical_stress(u), 4)
    print(
        "\nalpha_z(u) on the dome pushed down: "
        + " + ".join(f"{c:.3f} u^{k}" for k, c in enumerate(coeffs))
    )
    # For D >= R the cap integral is linear in D: F = xi 2 pi R^2 (a D - b R).
    first = np.polynomial.polynomial.polyint(coeffs)
    second = np.polynomial.polynomial.polyint(np.polynomial.polynomial.polymul(coeffs, [0, 1]))
    i0 = np.polynomial.polynomial.polyval(1, first)
    i1 = np.polynomial.polynomial.polyval(1, second)
    print(
        f"F(D >= R) = xi 2 pi R^2 ({i0:.4f} D - {i0 - i1:.4f} R) = "
        f"{xi * 2 * np.pi * R_M**2 * i0:.0f} N/m x D - "
        f"{xi * 2 * np.pi * R_M**3 * (i0 - i1):.1f} N"
    )
    print(
        "depths at the preset's xi_n:",
        ", ".join(f"{k} x static {depth_for(xi, k * WEIGHT_N) * 1e3:.1f} mm" for k in (1, 3, 4, 8)),
        f", force cap 218.7 N {depth_for(xi, 218.7) * 1e3:.0f} mm,"
        f" F(0.12 m) = {cap_lift_n(xi, 0.12):.0f} N",
    )

    print("\nvertical plate dragged, leading normal yawed by psi, per xi A d A_DOWN:")
    for psi in (0, 30, 60, 80):
        p = np.deg2rad(psi)
        f1, f2, f3 = fitted_f(0.0, 0.0, np.cos(p))
        print(
            f"  psi {psi}: drag {-(f2 + f1 * np.cos(p)) / A_DOWN:.3f}, "
            f"side {f1 * np.sin(p) / A_DOWN:.3f}, lift {-f3 / A_DOWN:.3f}"
        )


if __name__ == "__main__":
    main()
