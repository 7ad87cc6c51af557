"""Foot meshes: the built-in hemisphere's geometry, loading, and refusal of broken meshes."""

import numpy as np
import pytest
import trimesh

from lunarexp.contact.foot_mesh import (
    FootMeshError,
    hemisphere_grid,
    load_foot_mesh,
    mesh_faces,
    validate_foot_mesh,
)
from lunarexp.contact.rft import hemisphere_foot

R = 0.03


def _inscribed_hemisphere_area(radius, n_lon, n_lat):
    """Exact area of the lat/long mesh with vertices on the sphere, derived from its
    faces: the fan at the pole is n_lon isosceles triangles (apex at the pole), each band
    n_lon planar isosceles trapezoids with parallel sides 2 rho_i sin(pi/n_lon)
    (rho_i = R sin theta_i) at chord-midpoint radius rho_i cos(pi/n_lon), the cap a
    regular n_lon-gon of circumradius R."""
    h = np.pi / n_lon
    theta = np.linspace(0, np.pi / 2, n_lat + 1)
    rho, z = radius * np.sin(theta), -radius * np.cos(theta)
    half = rho * np.sin(h)
    mid = rho * np.cos(h)
    area = 0.0
    for k in range(n_lat):
        slant = np.hypot(mid[k + 1] - mid[k], z[k + 1] - z[k])
        area += n_lon * (half[k] + half[k + 1]) * slant
    cap = 0.5 * n_lon * radius**2 * np.sin(2 * h)
    return area + cap


def test_hemisphere_has_688_faces_and_is_a_valid_foot():
    mesh = hemisphere_foot(R)
    assert len(mesh.faces) == 688
    assert hemisphere_grid(688) == (43, 8)
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume > 0  # outward normals
    validate_foot_mesh(mesh, "hemisphere")


def test_hemisphere_area_is_three_pi_r_squared_less_the_inscribed_deficit():
    mesh = hemisphere_foot(R)
    n_lon, n_lat = hemisphere_grid(688)
    np.testing.assert_allclose(mesh.area, _inscribed_hemisphere_area(R, n_lon, n_lat), rtol=1e-12)
    # Bound, face by face: a flat face with its vertices on the sphere lies at distance
    # p = R cos(a) from the centre (a: angular radius of its circumcircle); its central
    # projection onto the sphere has area int R^2 p / r^3 dA <= A / cos^2 a, so the relative
    # deficit is <= sin^2 a. The largest circumcircle is half a cell diagonal,
    # a ~ sqrt(dtheta^2 + dphi^2) / 2; the cap polygon's deficit dphi^2 / 6 is below that.
    dphi, dtheta = 2 * np.pi / n_lon, np.pi / 2 / n_lat
    bound = np.sin(0.5 * np.hypot(dphi, dtheta)) ** 2  # 1.5 %
    deficit = 1 - mesh.area / (3 * np.pi * R**2)
    assert 0 < deficit < bound


def test_hemisphere_cap_is_flat_at_z0_facing_up_and_dome_below():
    mesh = hemisphere_foot(R)
    centroid, normal, area = mesh_faces(mesh)
    cap = normal[:, 2] > 1 - 1e-12
    assert cap.sum() == 43
    np.testing.assert_allclose(centroid[cap, 2], 0.0, atol=1e-15)
    assert mesh.vertices[:, 2].max() == pytest.approx(0.0, abs=1e-15)
    assert mesh.vertices[:, 2].min() == pytest.approx(-R)
    dome = ~cap
    assert np.all(centroid[dome, 2] < 0)
    # Outward on the dome: the normal points away from the centre.
    assert np.all(np.sum(normal[dome] * centroid[dome], axis=1) > 0)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("faces", [687, 10, 2 * 347])
def test_hemisphere_refuses_face_counts_it_cannot_build(faces):
    # 687 odd; 10 too small; 694 = 2 x 347 with 347 prime (only n_lat = 1).
    with pytest.raises(ValueError, match="cannot build"):
        hemisphere_foot(R, faces)


def test_hemisphere_round_trips_through_stl(tmp_path):
    path = tmp_path / "foot.stl"
    hemisphere_foot(R).export(path)
    mesh = load_foot_mesh(path)
    assert len(mesh.faces) == 688


TETRA_V = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
TETRA_OUT = "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"  # counter-clockwise seen from outside


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_outward_tetrahedron_loads(tmp_path):
    mesh = load_foot_mesh(_write(tmp_path, "tet.obj", TETRA_V + TETRA_OUT))
    assert mesh.volume == pytest.approx(1 / 6)


@pytest.mark.parametrize(
    "name, text, problem",
    [
        ("garbage.stl", "this is not a mesh\x00\x01", "garbage.stl"),
        ("empty.obj", "# nothing\n", "empty"),
        ("zero_area.obj", TETRA_V + "v 0.5 0 0\n" + TETRA_OUT + "f 1 5 2\n", "zero-area"),
        ("inward.obj", TETRA_V + "f 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n", "inward"),
        ("one_flipped.obj", TETRA_V + "f 1 2 3\nf 1 2 4\nf 1 4 3\nf 2 3 4\n", "winding"),
        ("open.obj", TETRA_V + "f 1 3 2\nf 1 2 4\nf 1 4 3\n", "watertight"),
        ("nan.obj", "v 0 0 0\nv 1 0 0\nv 0 nan 0\nv 0 0 1\n" + TETRA_OUT, "NaN"),
    ],
)
def test_broken_mesh_raises_foot_mesh_error_naming_the_file(tmp_path, name, text, problem):
    path = _write(tmp_path, name, text)
    with pytest.raises(FootMeshError, match=problem) as info:
        load_foot_mesh(path)
    assert name in str(info.value)
    assert isinstance(info.value, ValueError)


def test_missing_file_raises_foot_mesh_error(tmp_path):
    with pytest.raises(FootMeshError) as info:
        load_foot_mesh(tmp_path / "absent.stl")
    assert "absent.stl" in str(info.value)


def test_mesh_faces_are_float64_contiguous():
    centroid, normal, area = mesh_faces(trimesh.creation.box())
    for a in (centroid, normal, area):
        assert a.dtype == np.float64 and a.flags.c_contiguous
    np.testing.assert_allclose(area.sum(), 6.0)
