"""Undesired contact judged against the surface the robot stands on, alike for both models.

The surface is the terrain (rigid contact), or the soil surface ``soil_offset_m`` above it
along the terrain normal (RFT contact: the plane the RFT kernel lets a foot intrude into).
A body geom touches the surface when its signed distance to it is <= 0, so a base that sinks
into the soil counts as it would on rigid ground, where MuJoCo's contact keeps it at about 0.

The distance of a geom is the least over probe points fixed in it: for a box, the 3 x 3 x 3
lattice of its corners, edge and face midpoints and centre; for a capsule, its segment's two
ends and middle, less the radius. Each probe is compared with the surface's tangent plane
under it, n . (p - s) with s the surface point below p, which is n_z (p_z - z_ground) - soil
offset. Against a plane the corners (segment ends) are the extreme points, so on flat ground
the test is exact; over a curved surface a touch between probes a apart is missed by at most
the sagitta h'' (a / 2)^2 / 2. For the base (a = 0.15 m) on the gently sloped terrain, whose
second differences measure |h''| <= 0.54 / m at difficulty 0.75 and 0.22 / m at the
evaluation's 0.3, that is 1.5 mm and 0.6 mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True)
class SurfaceProbes:
    """Probe points of some geoms, grouped by geom (geom k owns ``start[k]:start[k + 1]``)."""

    geom: np.ndarray  # (P,) position of the owning geom in the geom list given
    local_m: np.ndarray  # (P, 3) probe in the geom's frame, m
    radius_m: np.ndarray  # (P,) distance subtracted (capsule radius; 0 for a box)
    start: np.ndarray  # (G,) first probe of each geom


def surface_probes(geom_type: np.ndarray, geom_size: np.ndarray) -> SurfaceProbes:
    """Probes of geoms given by MuJoCo type (G,) and size (G, 3): boxes (half sizes) and
    capsules (radius, half length along the geom's z); other types raise ValueError."""
    lattice = np.stack(np.meshgrid(*[[-1.0, 0.0, 1.0]] * 3, indexing="ij"), -1).reshape(-1, 3)
    axis = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    geom, local, radius, start = [], [], [], []
    for k, (kind, size) in enumerate(
        zip(np.asarray(geom_type), np.asarray(geom_size, float), strict=True)
    ):
        start.append(len(geom))
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            pts, r = lattice * size, 0.0
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            pts, r = axis * size[1], size[0]
        else:
            raise ValueError(f"geom {k}: type {int(kind)} has no surface probes (box or capsule)")
        geom += [k] * len(pts)
        local.append(pts)
        radius += [r] * len(pts)
    return SurfaceProbes(np.array(geom), np.concatenate(local), np.array(radius), np.array(start))


def surface_gaps_m(
    probes: SurfaceProbes,
    geom_xpos: np.ndarray,
    geom_xmat: np.ndarray,
    ground_under,
    soil_offset_m: float,
) -> np.ndarray:
    """(N, G) signed distance (m) of each geom to the surface; <= 0 is a touch.

    ``geom_xpos`` (N, G, 3) and ``geom_xmat`` (N, G, 9): world position and row-major
    rotation (geom -> world) of the probed geoms, in their order. ``ground_under(xy)`` gives
    the terrain height (...) and unit upward normal (..., 3) at world points xy (..., 2).
    ``soil_offset_m``: the surface's height above the terrain along its normal (0 = rigid).
    """
    n = geom_xpos.shape[0]
    rot = geom_xmat.reshape(n, -1, 3, 3)[:, probes.geom]
    points = geom_xpos[:, probes.geom] + np.einsum("npij,pj->npi", rot, probes.local_m)
    ground_z, normal = ground_under(points[..., :2])
    gaps = normal[..., 2] * (points[..., 2] - ground_z) - soil_offset_m - probes.radius_m
    return np.minimum.reduceat(gaps, probes.start, axis=1)
