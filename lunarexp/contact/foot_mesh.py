"""Foot meshes for the RFT contact model: loading, validation, the built-in hemisphere.

Conventions: foot (body) frame, metres, z up; faces wound counter-clockwise seen from
outside, so face normals point out of the foot. The RFT model needs exactly that: every
face's outward normal decides whether it leads, so a mesh that is not closed or is wound
inconsistently gives wrong forces silently, and is refused here instead.
"""

from __future__ import annotations

import math
import os

import numpy as np
import trimesh


class FootMeshError(ValueError):
    """A foot mesh that cannot be used by the RFT model; the message names the file."""


def validate_foot_mesh(mesh: trimesh.Trimesh, name: str) -> None:
    """Raise FootMeshError (message starts with ``name``) unless ``mesh`` is a closed,
    consistently and outward wound triangle mesh with finite vertices and no zero-area
    face."""
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces)
    if len(faces) == 0 or len(vertices) == 0:
        raise FootMeshError(f"{name}: mesh is empty (no faces)")
    if not np.all(np.isfinite(vertices)):
        raise FootMeshError(f"{name}: mesh has NaN or infinite vertex coordinates")
    triangles = vertices[faces]
    area = 0.5 * np.linalg.norm(
        np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]), axis=1
    )
    # Relative to the mesh's size, so the check does not depend on its units.
    extent = float(np.ptp(vertices, axis=0).max())
    degenerate = np.flatnonzero(area <= 1e-12 * extent * extent)
    if degenerate.size:
        raise FootMeshError(
            f"{name}: {degenerate.size} degenerate (zero-area) face(s), first index {degenerate[0]}"
        )
    # STL and unprocessed loads keep duplicated vertices; closedness is about the surface.
    merged = trimesh.Trimesh(vertices=vertices, faces=faces, process=True)
    if not merged.is_watertight:
        raise FootMeshError(f"{name}: mesh is not watertight (open edges)")
    if not merged.is_winding_consistent:
        raise FootMeshError(f"{name}: inconsistent face winding (some normals flipped)")
    if not merged.volume > 0.0:
        raise FootMeshError(
            f"{name}: normals point inward (signed volume {merged.volume:.3g} <= 0)"
        )


def load_foot_mesh(path) -> trimesh.Trimesh:
    """Load and validate a foot mesh file (any format trimesh reads: STL, OBJ, PLY, ...).

    Vertices are read in the file's units, taken as metres in the foot frame. Raises
    FootMeshError naming the file when it cannot be read, is not a triangle mesh, or fails
    :func:`validate_foot_mesh`.
    """
    name = os.fspath(path)
    try:
        loaded = trimesh.load(name, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for unreadable input
        raise FootMeshError(f"{name}: cannot read as a mesh ({type(exc).__name__}: {exc})") from exc
    if not isinstance(loaded, trimesh.Trimesh):
        raise FootMeshError(f"{name}: not a triangle mesh (got {type(loaded).__name__})")
    validate_foot_mesh(loaded, name)
    return loaded


def mesh_faces(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-face centroid (F, 3) m, unit outward normal (F, 3) and area (F,) m^2, foot frame,
    as C-contiguous float64 arrays for the RFT kernel."""
    return (
        np.ascontiguousarray(mesh.triangles_center, dtype=np.float64),
        np.ascontiguousarray(mesh.face_normals, dtype=np.float64),
        np.ascontiguousarray(mesh.area_faces, dtype=np.float64),
    )


def hemisphere_grid(faces: int) -> tuple[int, int]:
    """(longitudes, latitude bands) of the hemisphere mesh with ``faces`` faces.

    The dome has a triangle fan at the pole and two triangles per cell of the other bands,
    n_lon (2 n_lat - 1) faces; the flat cap is a fan of n_lon more: 2 n_lon n_lat in all.
    Of the factorisations, the one whose cells are closest to square (equator cell width
    2 pi / n_lon against band height (pi / 2) / n_lat, i.e. n_lon ~ 4 n_lat) is taken;
    688 gives 43 longitudes x 8 bands.
    """
    if faces % 2 or faces < 2 * 6 * 2:
        raise ValueError(
            f"hemisphere_foot: cannot build {faces} faces; the lat/long construction makes "
            "2 x n_lon x n_lat faces with n_lon >= 6 and n_lat >= 2"
        )
    half = faces // 2
    pairs = [(half // n_lat, n_lat) for n_lat in range(2, half // 6 + 1) if half % n_lat == 0]
    if not pairs:
        raise ValueError(
            f"hemisphere_foot: cannot build {faces} faces; {half} = n_lon x n_lat has no "
            "factorisation with n_lon >= 6 and n_lat >= 2"
        )
    return min(pairs, key=lambda p: abs(math.log(p[0] / (4.0 * p[1]))))


def hemisphere_foot(radius_m: float, faces: int = 688) -> trimesh.Trimesh:
    """Closed hemisphere foot mesh: origin at the sphere centre, flat cap in z = 0 facing up
    (+z), dome below (down to z = -radius_m), outward normals, exactly ``faces`` faces.

    Vertices lie on the sphere (an inscribed polyhedron), at polar angles k (pi/2) / n_lat
    from the bottom pole and longitudes 2 pi j / n_lon (see :func:`hemisphere_grid`).
    Raises ValueError for face counts this construction cannot produce.
    """
    if not radius_m > 0.0:
        raise ValueError(f"hemisphere_foot: radius_m must be > 0, got {radius_m}")
    n_lon, n_lat = hemisphere_grid(faces)
    theta = np.linspace(0.0, 0.5 * np.pi, n_lat + 1)[1:]  # polar angle from the bottom pole
    phi = 2.0 * np.pi * np.arange(n_lon) / n_lon
    ring = np.stack(
        [
            np.outer(np.sin(theta), np.cos(phi)),
            np.outer(np.sin(theta), np.sin(phi)),
            np.outer(-np.cos(theta), np.ones(n_lon)),
        ],
        axis=-1,
    ).reshape(-1, 3)
    bottom, top = n_lat * n_lon, n_lat * n_lon + 1
    vertices = radius_m * np.vstack([ring, [[0.0, 0.0, -1.0], [0.0, 0.0, 0.0]]])
    j = np.arange(n_lon)
    jn = (j + 1) % n_lon
    # Counter-clockwise seen from outside: below the dome phi runs clockwise, so the fan
    # is (pole, j+1, j); on the cap, seen from above, (centre, j, j+1).
    tris = [np.stack([np.full(n_lon, bottom), jn, j], axis=1)]
    for k in range(n_lat - 1):
        lo, hi = k * n_lon, (k + 1) * n_lon
        tris.append(np.stack([lo + j, lo + jn, hi + jn], axis=1))
        tris.append(np.stack([lo + j, hi + jn, hi + j], axis=1))
    rim = (n_lat - 1) * n_lon
    tris.append(np.stack([np.full(n_lon, top), rim + j, rim + jn], axis=1))
    return trimesh.Trimesh(vertices=vertices, faces=np.vstack(tris), process=False)
