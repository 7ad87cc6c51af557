"""The height/normal query against MuJoCo's own heightfield: rays, contacts, a resting sphere."""

import mujoco
import numpy as np
import pytest

from lunarexp.config.schema import TerrainConfig, TerrainKind
from lunarexp.terrain.heightfield import Terrain

RAY_TOP_M = 5.0
DOWN = np.array([0.0, 0.0, -1.0])


def compile_ground(terrain, difficulty, extra=None):
    spec = mujoco.MjSpec()
    terrain.add_to_spec(spec, difficulty)
    if extra is not None:
        extra(spec)
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def ray_down(model, data, x, y):
    """World z and normal of the first surface hit by a vertical ray from RAY_TOP_M."""
    z, normals = np.empty(len(x)), np.empty((len(x), 3))
    geom = np.zeros(1, np.int32)
    for k in range(len(x)):
        dist = mujoco.mj_ray(
            model, data, np.array([x[k], y[k], RAY_TOP_M]), DOWN, None, 1, -1, geom, normals[k]
        )
        assert dist >= 0.0
        z[k] = RAY_TOP_M - dist
    return z, normals


def grid_points(terrain, rng, n):
    """Random points, half of them within 1e-7..1e-3 cells of a cell diagonal, on both sides."""
    i = rng.integers(0, terrain.nx - 1, n)
    j = rng.integers(0, terrain.ny - 1, n)
    s = rng.uniform(0, 1, n)
    t = rng.uniform(0, 1, n)
    near = np.arange(n) < n // 2
    offset = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-7, -3, n)
    t[near] = np.clip(s[near] + offset[near], 0.0, 1.0)
    x = -0.5 * terrain.size_m + (i + s) * terrain.dx_m
    y = -0.5 * terrain.size_m + (j + t) * terrain.dy_m
    return x, y, s, t


@pytest.fixture(scope="module")
def rect_terrain():
    # nx != ny, so dx != dy and rows cannot be confused with columns; random heights.
    unit = np.random.default_rng(11).uniform(0.0, 0.25, size=(7, 10))
    unit -= unit.min()
    return Terrain("perlin", 3.0, 1, 1, unit)


@pytest.fixture(scope="module")
def perlin_terrain():
    cfg = TerrainConfig(
        kind=TerrainKind.perlin, size_m=4.0, resolution_m=0.1, max_height_m=0.3, wavelength_m=1.5
    )
    return Terrain.from_config(cfg, seed=2, rows=2, cols=2)


def test_mujoco_splits_each_cell_along_the_low_x_low_y_to_high_x_high_y_diagonal():
    # One raised vertex (row 1, column 1) of height H on a 3 x 3 grid over [-1, 1]^2 (1 m cells;
    # symmetric, so only the diagonal is pinned here; rect_terrain pins the row/column layout).
    # Cell-local fractions (s, t); heights derived by hand for the split (j, i)-(j+1, i+1), and
    # what the other split (j, i+1)-(j+1, i) would give:
    #   lower-left cell, (0.6, 0.2): triangle (0,0),(0,1),(1,1) -> t H = 0.2 H   (other: 0)
    #   lower-left cell, (0.2, 0.6): triangle (0,0),(1,0),(1,1) -> s H = 0.2 H   (other: 0)
    #   lower-right cell, (0.2, 0.6): H is its (j+1, i) corner -> (t - s) H = 0.4 H (other: 0.6 H)
    #   lower-right cell, (0.6, 0.2): triangle without that corner -> 0          (other: 0.2 H)
    H = 0.2
    unit = np.zeros((3, 3))
    unit[1, 1] = H
    terrain = Terrain("perlin", 2.0, 1, 1, unit)
    model, data = compile_ground(terrain, 1.0)
    x = np.array([-1.0 + 0.6, -1.0 + 0.2, 0.0 + 0.2, 0.0 + 0.6])
    y = np.array([-1.0 + 0.2, -1.0 + 0.6, -1.0 + 0.6, -1.0 + 0.2])
    expected = np.array([0.2, 0.2, 0.4, 0.0]) * H
    z_ray, _ = ray_down(model, data, x, y)
    np.testing.assert_allclose(z_ray, expected, atol=1e-9)
    z_query, _ = terrain.height_and_normal(x, y, 1.0)
    np.testing.assert_allclose(z_query, expected, atol=1e-12)


@pytest.mark.parametrize("name", ["rect_terrain", "perlin_terrain"])
def test_query_matches_mujoco_rays_on_both_triangle_halves(name, request):
    terrain = request.getfixturevalue(name)
    difficulty = 0.6
    model, data = compile_ground(terrain, difficulty)
    rng = np.random.default_rng(4)
    x, y, s, t = grid_points(terrain, rng, 2000)
    z_ray, n_ray = ray_down(model, data, x, y)
    z, n = terrain.height_and_normal(x, y, difficulty)
    np.testing.assert_allclose(z, z_ray, atol=1e-6)
    # Away from edges (where the hit triangle is ambiguous) the normals are the triangle's.
    inside = (np.abs(s - t) > 1e-5) & (np.minimum(s, t) > 1e-5) & (np.maximum(s, t) < 1 - 1e-5)
    assert (inside & (t > s)).sum() > 500 and (inside & (s > t)).sum() > 500
    np.testing.assert_allclose(n[inside], n_ray[inside], atol=1e-6)


def test_mujoco_stores_data_scaled_by_the_field_maximum(perlin_terrain):
    model, _ = compile_ground(perlin_terrain, 0.5)
    heights = perlin_terrain.heights_m(0.5)
    assert model.hfield_size[0, 2] == pytest.approx(heights.max())
    np.testing.assert_allclose(
        model.hfield_data.reshape(heights.shape) * model.hfield_size[0, 2], heights, atol=1e-7
    )


def triangle_centroids(terrain, rng, n):
    """Centroids of random triangles, (s, t) = (2/3, 1/3) or (1/3, 2/3) of their cell."""
    i = rng.integers(0, terrain.nx - 1, n)
    j = rng.integers(0, terrain.ny - 1, n)
    s = np.where(rng.uniform(size=n) < 0.5, 2 / 3, 1 / 3)
    x = -0.5 * terrain.size_m + (i + s) * terrain.dx_m
    y = -0.5 * terrain.size_m + (j + 1 - s) * terrain.dy_m
    return x, y


def add_probe_sphere(radius_m, margin_m=0.0, slide_only=False, **geom):
    def extra(spec):
        body = spec.worldbody.add_body(name="probe", pos=[0, 0, 1.0])
        if slide_only:
            body.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
        else:
            body.add_freejoint()
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[radius_m, 0, 0],
            margin=margin_m,
            condim=1,
            **geom,
        )

    return extra


def test_sphere_contact_with_the_hfield_is_at_the_queried_surface(perlin_terrain):
    # A sphere whose centre is (r - p) from the queried triangle's plane, straight above the
    # query point at z + (r - p) / n_z, penetrates by p; its foot point is r |n_xy| <= 3 mm
    # from the centroid, inside the 0.1 m triangle, so MuJoCo's contact is with that triangle.
    difficulty, radius, depth = 1.0, 0.01, 1e-3
    model, data = compile_ground(perlin_terrain, difficulty, add_probe_sphere(radius))
    x, y = triangle_centroids(perlin_terrain, np.random.default_rng(1), 60)
    z, n = perlin_terrain.height_and_normal(x, y, difficulty)
    for k in range(len(x)):
        data.qpos[:3] = [x[k], y[k], z[k] + (radius - depth) / n[k, 2]]
        data.qpos[3:] = [1, 0, 0, 0]
        mujoco.mj_forward(model, data)
        assert data.ncon >= 1
        deepest = min(data.contact[: data.ncon], key=lambda c: c.dist)
        assert deepest.dist == pytest.approx(-depth, abs=1e-6)
        # contact normal points from geom1 (hfield) to geom2 (sphere): the upward normal.
        np.testing.assert_allclose(deepest.frame[:3], n[k], atol=1e-6)


def test_dropped_sphere_rests_at_the_queried_height_plus_radius(perlin_terrain):
    # A sphere on a vertical slide joint (frictionless, condim 1) dropped 2 cm onto the field.
    # Touching a plane of normal n, its centre is r / n_z above the surface point below it.
    # MuJoCo's soft contact at rest penetrates by (1 - d) |a0| / (d k), k = d / (dmax tc zeta)^2
    # (MuJoCo docs, "Solver parameters"). The sphere's priority makes its solref (tc, zeta) =
    # (5e-4, 1) the contact's (otherwise it is mixed with the hfield's default 0.02); with
    # solimp dmin 0.9 (the penetration is far below its 1 mm width), dmax 0.95, g = 9.81:
    # 0.1 * 9.81 * (0.95 * 5e-4)^2 / 0.9^2 = 2.7e-7 m. The tolerance, 5e-7 m, leaves room for
    # MuJoCo's diagonal approximation of the constraint mass on a slope (a few per cent of n_z).
    difficulty, radius, tc = 1.0, 0.01, 5e-4
    penetration_m = 0.1 * 9.81 * (0.95 * tc) ** 2 / 0.9**2
    extra = add_probe_sphere(radius, slide_only=True, solref=[tc, 1.0], priority=1)
    x, y = triangle_centroids(perlin_terrain, np.random.default_rng(2), 8)
    z, n = perlin_terrain.height_and_normal(x, y, difficulty)
    assert n[:, 2].min() < 0.98  # some of them on a real slope
    for k in range(len(x)):
        spec = mujoco.MjSpec()
        perlin_terrain.add_to_spec(spec, difficulty)
        extra(spec)
        spec.option.timestep = tc / 2
        spec.body("probe").pos = [x[k], y[k], 0.0]
        model = spec.compile()
        data = mujoco.MjData(model)
        rest = z[k] + radius / n[k, 2]
        data.qpos[0] = rest + 0.02
        mujoco.mj_step(model, data, nstep=int(0.3 / model.opt.timestep))
        assert abs(data.qvel[0]) < 1e-6
        assert data.qpos[0] == pytest.approx(rest - penetration_m, abs=5e-7)


def test_flat_terrain_is_a_plane_at_zero(perlin_terrain):
    flat = Terrain.flat()
    model, data = compile_ground(flat, 0.0)
    assert model.geom_type[0] == mujoco.mjtGeom.mjGEOM_PLANE
    x = np.array([0.0, 37.0, -80.0])
    z_ray, n_ray = ray_down(model, data, x, x[::-1])
    np.testing.assert_allclose(z_ray, 0.0, atol=1e-12)
    z, n = flat.height_and_normal(x, x[::-1], 0.0)
    np.testing.assert_allclose(n, n_ray, atol=1e-12)
