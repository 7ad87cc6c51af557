"""Tiled terrain without the simulator: heights, tiles, spawn points, flat ground, query."""

import numpy as np
import pytest

from lunarexp.config.schema import TerrainConfig, TerrainKind
from lunarexp.terrain.heightfield import Terrain, row_amplitude_map
from lunarexp.terrain.perlin import perlin_heightmap

CFG = TerrainConfig(
    kind=TerrainKind.perlin, size_m=12.0, resolution_m=0.1, max_height_m=0.3, wavelength_m=3.0
)
ROWS, COLS = 4, 3
# Edge band of this 12 m field: tiles of 3 x 4 m, the smaller side 3 m: flat 3 / 12 = 0.25 m,
# fade 3 / 3 = 1 m, so the untouched interior is |x|, |y| <= 6 - 1.25 = 4.75 m.
EDGE_FLAT_M, EDGE_FADE_M = 0.25, 1.0
INTERIOR = slice(13, 108)  # grid indices with |-6 + 0.1 i| <= 4.75 (4.7 m)


def edge_factor(coord_m):
    """w of the module's convention: 0 in the flat band, quintic smoothstep over the fade."""
    t = np.clip((6.0 - np.abs(coord_m) - EDGE_FLAT_M) / EDGE_FADE_M, 0.0, 1.0)
    return 10 * t**3 - 15 * t**4 + 6 * t**5


@pytest.fixture(scope="module")
def terrain():
    return Terrain.from_config(CFG, seed=5, rows=ROWS, cols=COLS)


def test_grid_has_one_vertex_per_resolution_step(terrain):
    assert (terrain.ny, terrain.nx) == (121, 121)
    assert terrain.dx_m == pytest.approx(0.1)


def test_difficulty_zero_is_flat_at_height_zero(terrain):
    np.testing.assert_array_equal(terrain.heights_m(0.0), 0.0)
    z, n = terrain.height_and_normal(np.array([-3.0, 0.0, 4.2]), np.array([1.0, 0.0, -5.5]), 0.0)
    np.testing.assert_array_equal(z, 0.0)
    np.testing.assert_array_equal(n, [[0.0, 0.0, 1.0]] * 3)


def test_field_minimum_is_zero_and_range_within_max_height(terrain):
    for difficulty in (0.3, 1.0):
        h = terrain.heights_m(difficulty)
        assert h.min() == 0.0
        assert 0.0 < h.max() <= difficulty * CFG.max_height_m + 1e-12
    np.testing.assert_allclose(terrain.heights_m(0.3), 0.3 * terrain.heights_m(1.0), atol=1e-15)


def test_heights_are_one_noise_field_times_the_row_amplitude(terrain):
    # Derived from the convention: h = d * max_h * w(x) w(y) (a(y) * n - min(a * n)), with n
    # the unit Perlin map of the same seed (cfg.seed + run seed) and w the edge fade. So inside
    # the interior h / (d * max_h) - a * n is one constant: no per-tile offsets, no cliffs.
    n = perlin_heightmap(121, 121, 0.1, 3.0, CFG.octaves, np.random.default_rng(CFG.seed + 5))
    y = -6.0 + 0.1 * np.arange(121)
    a = row_amplitude_map(y, 12.0, ROWS)
    h = terrain.heights_m(0.8) / (0.8 * 0.3)
    rest = h - a[:, None] * n
    assert np.ptp(rest[INTERIOR, INTERIOR]) < 1e-12
    scaled = a[:, None] * n
    w = edge_factor(y)
    np.testing.assert_allclose(h, w[:, None] * w[None, :] * (scaled - scaled.min()), atol=1e-12)


def test_edge_band_is_flat_at_zero_and_the_query_continues_it_past_the_border(terrain):
    h = terrain.heights_m(1.0)
    band = np.abs(-6.0 + 0.1 * np.arange(121)) >= 6.0 - EDGE_FLAT_M - 1e-9  # 3 vertices a side
    assert band.sum() == 6
    assert (h[band, :] == 0.0).all() and (h[:, band] == 0.0).all()
    # Past the border: the flat ground at z = 0 with a vertical normal (MuJoCo's edge ring).
    x = np.array([6.0, 6.01, 9.0, -40.0, 2.0, -3.0])
    y = np.array([0.0, 1.0, 7.5, -40.0, 6.5, -20.0])
    z, normal = terrain.height_and_normal(x, y, 1.0)
    np.testing.assert_array_equal(z, 0.0)
    np.testing.assert_array_equal(normal, [[0.0, 0.0, 1.0]] * len(x))
    assert terrain.interior_half_m == pytest.approx(4.75)


def test_uniform_amplitude_gives_every_row_the_same_relief():
    uniform = Terrain.from_config(
        TerrainConfig(
            kind=TerrainKind.perlin,
            size_m=12.0,
            resolution_m=0.1,
            max_height_m=0.3,
            wavelength_m=3.0,
            uniform_amplitude=True,
        ),
        seed=5,
        rows=ROWS,
        cols=COLS,
    )
    n = perlin_heightmap(121, 121, 0.1, 3.0, CFG.octaves, np.random.default_rng(CFG.seed + 5))
    h = uniform.heights_m(1.0)
    # h = d * max_h * (n - min n) in the interior: relief ratio d * max_h = 0.3 in every row.
    rows = [
        slice(max(r * 30 + 8, INTERIOR.start), min(r * 30 + 23, INTERIOR.stop)) for r in range(ROWS)
    ]
    ratios = [h[mid, INTERIOR].std() / n[mid, INTERIOR].std() for mid in rows]
    np.testing.assert_allclose(ratios, 0.3, rtol=1e-9)


def test_tile_amplitude_grows_with_row_as_r_plus_one_over_rows(terrain):
    # In the middle of tile row r the relief is (r + 1) / rows times the unit noise: the ratio
    # of standard deviations of heights and noise over that plateau is d * max_h * (r + 1) / rows.
    n = perlin_heightmap(121, 121, 0.1, 3.0, CFG.octaves, np.random.default_rng(CFG.seed + 5))
    h = terrain.heights_m(1.0)
    ratios = []
    for r in range(ROWS):
        mid = slice(r * 30 + 8, r * 30 + 23)  # central half of the 3 m (30-cell) row
        inner = slice(max(mid.start, INTERIOR.start), min(mid.stop, INTERIOR.stop))
        ratios.append(h[inner, INTERIOR].std() / n[inner, INTERIOR].std())
    np.testing.assert_allclose(ratios, 0.3 * (np.arange(ROWS) + 1) / ROWS, rtol=1e-9)


def test_row_amplitude_map_is_continuous_and_flat_at_row_centres():
    size, rows, blend = 12.0, 4, 0.75
    step = 1e-4
    y = np.arange(-6.0, 6.0, step)
    a = row_amplitude_map(y, size, rows, blend)
    # Quintic smoothstep of height 1/rows over blend: max slope (15/8) / (rows * blend).
    assert np.abs(np.diff(a)).max() <= 15 / 8 / (rows * blend) * step * (1 + 1e-9)
    centres = -6.0 + (np.arange(rows) + 0.5) * size / rows
    np.testing.assert_allclose(
        row_amplitude_map(centres, size, rows, blend), (np.arange(rows) + 1) / rows
    )
    # Plateau: +-(row depth - blend) / 2 around each centre keeps the row's factor.
    np.testing.assert_allclose(
        row_amplitude_map(centres + 1.1, size, rows, blend), (np.arange(rows) + 1) / rows
    )


def test_spawn_points_are_tile_centres_cycling_over_tiles(terrain):
    ids = np.arange(2 * ROWS * COLS + 1)
    xy = terrain.spawn_xy(ids)
    assert xy.shape == (len(ids), 2)
    # Tile k = id % 12: row k // 3 along y (3 m deep), column k % 3 along x (4 m wide).
    np.testing.assert_allclose(xy[0], [-4.0, -4.5])
    np.testing.assert_allclose(xy[5], [4.0, -1.5])
    np.testing.assert_allclose(xy[11], [4.0, 4.5])
    np.testing.assert_allclose(xy[12], xy[0])
    np.testing.assert_allclose(
        terrain.tile_difficulty_factor(ids[:12]), np.repeat([0.25, 0.5, 0.75, 1.0], 3)
    )


def test_query_is_exact_at_vertices_and_linear_along_edges(terrain):
    h = terrain.heights_m(0.7)
    j, i = 37, 81
    x, y = -6.0 + 0.1 * i, -6.0 + 0.1 * j
    z, _ = terrain.height_and_normal(np.array([x, x + 0.03]), np.array([y, y]), 0.7)
    assert z[0] == pytest.approx(h[j, i], abs=1e-12)
    # Along the bottom edge of the cell (t = 0): linear between (j, i) and (j, i + 1).
    assert z[1] == pytest.approx(0.7 * h[j, i] + 0.3 * h[j, i + 1], abs=1e-12)


def test_normal_is_unit_upward_and_matches_height_finite_differences(terrain):
    rng = np.random.default_rng(0)
    cell = rng.integers(0, 119, size=(200, 2))
    # Deep inside either triangle (|s - t| >= 0.2, 0.1 from the cell border): the height is
    # linear there, so central differences of step 1e-3 cells give the slope exactly.
    s = rng.uniform(0.1, 0.9, 200)
    t = np.clip(s + rng.choice([-1, 1], 200) * rng.uniform(0.2, 0.8, 200), 0.1, 0.9)
    keep = np.abs(s - t) >= 0.2
    x = -6.0 + 0.1 * (cell[keep, 0] + s[keep])
    y = -6.0 + 0.1 * (cell[keep, 1] + t[keep])
    z, n = terrain.height_and_normal(x, y, 1.0)
    d = 1e-4
    h = terrain.height_and_normal
    gx = (h(x + d, y, 1.0)[0] - h(x - d, y, 1.0)[0]) / (2 * d)
    gy = (h(x, y + d, 1.0)[0] - h(x, y - d, 1.0)[0]) / (2 * d)
    expected = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
    expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
    np.testing.assert_allclose(n, expected, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-12)
    assert (n[:, 2] > 0).all()


def test_query_broadcasts_over_any_shape(terrain):
    x = np.linspace(-5, 5, 12).reshape(3, 4)
    z, n = terrain.height_and_normal(x, 0.5, 0.5)
    assert z.shape == (3, 4) and n.shape == (3, 4, 3)
    z1, n1 = terrain.height_and_normal(x.ravel()[5], 0.5, 0.5)
    assert z1.shape == () and n1.shape == (3,)
    assert z1 == z.ravel()[5]


def test_query_outside_the_field_clamps_to_the_border(terrain):
    z_out, n_out = terrain.height_and_normal(
        np.array([9.0, -2.0, -50.0]), np.array([1.3, 7.0, -50.0]), 1.0
    )
    z_in, n_in = terrain.height_and_normal(
        np.array([6.0, -2.0, -6.0]), np.array([1.3, 6.0, -6.0]), 1.0
    )
    np.testing.assert_array_equal(z_out, z_in)
    np.testing.assert_array_equal(n_out, n_in)


def test_flat_terrain_is_zero_with_vertical_normal():
    flat = Terrain.from_config(TerrainConfig(kind=TerrainKind.flat), seed=3, rows=2, cols=2)
    assert flat.kind == "flat"
    z, n = flat.height_and_normal(np.array([[0.3, -100.0]]), np.array([[7.0, 2.0]]), 0.9)
    np.testing.assert_array_equal(z, [[0.0, 0.0]])
    np.testing.assert_array_equal(n, [[[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]])
    np.testing.assert_allclose(flat.spawn_xy([0, 3]), [[-6.0, -6.0], [6.0, 6.0]])


def test_terrain_is_immutable_and_rejects_bad_difficulty(terrain):
    with pytest.raises(AttributeError):
        terrain.rows = 9
    with pytest.raises(ValueError):
        terrain._unit_m[0, 0] = 1.0
    with pytest.raises(ValueError):
        terrain.heights_m(1.5)


def test_a_difficulty_change_gives_the_model_a_fresh_compile_would():
    # Regression: patching hfield data in place left MuJoCo's derived collision data (geom
    # size, BVH) at the old heights; standing feet sank ~2 cm into the raised field.
    import torch

    from lunarexp.config import compose
    from lunarexp.envs import make_env

    cfg = compose(["terrain=perlin_gentle", "runtime.sim_threads=1"])
    fresh = make_env(cfg, num_envs=4, seed=0, terrain_difficulty=0.2)
    raised = make_env(cfg, num_envs=4, seed=0, terrain_difficulty=0.0)
    raised.set_terrain_difficulty(0.2)
    for name in ("hfield_data", "hfield_size", "geom_size", "geom_aabb", "bvh_aabb"):
        np.testing.assert_array_equal(
            getattr(raised.model, name), getattr(fresh.model, name), err_msg=name
        )
    heights = []
    for env in (fresh, raised):
        env.reset()
        for _ in range(30):
            env.step(torch.zeros(4, 12))
        ground_z, _ = env.ground_under(env.foot_positions_w()[..., :2])
        heights.append(env.foot_positions_w()[..., 2] - ground_z)  # ~ the 3 cm foot radius
    np.testing.assert_allclose(heights[1], heights[0], atol=1e-9)
    assert (np.abs(heights[0] - 0.03) < 0.005).all()
