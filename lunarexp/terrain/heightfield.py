"""Ground geometry shared by all environments: a flat plane, or a tiled Perlin heightfield.

Frames and conventions (world frame, z up, metres):

* The heightfield geom sits at the world origin, unrotated. Its vertex grid has ``nx``
  columns along x and ``ny`` rows along y; vertex ``(row j, column i)`` lies at
  ``x = -size_m/2 + i * dx_m``, ``y = -size_m/2 + j * dy_m`` (``dx_m = size_m / (nx - 1)``), i.e.
  row 0 is at -y and column 0 at -x, as MuJoCo lays out ``hfield_data`` (row-major, nrow = ny).
* Heights: ``heights_m(difficulty)[j, i]`` is the world z of vertex (j, i). Height 0 is the
  flat ground level at difficulty 0 (and of the flat terrain); at difficulty d > 0 the field is
  ``d * unit`` with ``unit = max_height_m * (a(y) * n(x, y) - min(a * n))``, where ``n`` is one
  continuous zero-mean unit Perlin field and ``a(y)`` the tile amplitude map. So the minimum of
  the field is exactly 0 (what MuJoCo's heightfield base needs) and the mean ground level rises
  with difficulty, by about ``d * max_height_m / 2``: spawn heights must come from
  ``height_and_normal`` at ``spawn_xy``, not from 0.
* Edge: the relief fades out towards the field's border, so that the border is exactly flat
  at height 0 and the ground goes on past it at that height for both contact models.
  ``unit`` is multiplied by ``w(x) w(y)``, where ``w`` is 0 within ``edge_flat_m`` of the
  border and rises to 1 over the next ``edge_fade_m`` along a quintic smoothstep (C2, no
  step). Past the border MuJoCo collides with a flat ring of boxes whose top is z = 0
  (``EDGE_RING_M`` wide), and the height query, which clamps to the border, returns 0 with
  a vertical normal: the rigid ground, and the soil layer on top of it, continue flat.
* Tiles: the field is split into ``rows x cols`` tiles, row ``r`` along y (from -y), column
  ``c`` along x (from -x). Environment ``i`` uses tile ``k = i % (rows * cols)``,
  ``r = k // cols``, ``c = k % cols``; its amplitude factor is ``(r + 1) / rows``. The amplitude
  map ``a(y)`` equals the row's factor in the middle of each tile row and changes across each
  interior row border with a quintic smoothstep of width ``blend_m`` centred on the border, so
  there are no cliffs and every tile centre (spawn point) lies in its own row's plateau.
* Triangulation (measured with ``mujoco.mj_ray``, MuJoCo 4.0.1, see tests/terrain): each grid
  cell ``(j..j+1, i..i+1)`` is split along the diagonal from vertex ``(j, i)`` to
  ``(j + 1, i + 1)`` (from low x, low y to high x, high y). With cell-local fractions
  ``s = (x - x_i) / dx_m`` and ``t = (y - y_j) / dy_m``, the half ``s >= t`` is the triangle
  ``(j, i), (j, i+1), (j+1, i+1)`` and the half ``t > s`` the triangle
  ``(j, i), (j+1, i), (j+1, i+1)``; heights are linear on each triangle.
* MuJoCo storage: ``hfield_size = [size_m/2, size_m/2, z_top_m, base_m]`` with
  ``z_top_m = max(heights)`` (``Z_TOP_EPS_M`` for an all-zero field) and
  ``hfield_data = heights / z_top_m`` in [0, 1]. MuJoCo rescales ``userdata`` to [0, 1] at
  compile as ``(v - min) / (max - min)`` (measured); since our data already spans exactly
  [0, 1] (or is all zero) that rescale leaves it unchanged, and the physical height MuJoCo
  collides with is ``hfield_data * z_top_m`` (float32 data: ~1e-8 m rounding).
"""

from __future__ import annotations

import mujoco
import numba
import numpy as np

from lunarexp.config import option_value
from lunarexp.terrain.perlin import perlin_heightmap, quintic_fade

#: hfield size[2] used for an all-zero field (MuJoCo needs a positive top).
Z_TOP_EPS_M: float = 1e-6
#: Depth of the heightfield's solid base below z = 0 (MuJoCo hfield size[3]).
BASE_M: float = 0.1
#: Width of the flat ground ring around a Perlin field, m: wider than any training episode
#: can take a robot past the border (20 s at up to sqrt(2) m/s from a spawn 3 m inside).
EDGE_RING_M: float = 50.0
#: Half side of the flat terrain's plane geom (MuJoCo planes collide as infinite planes;
#: the size only sets how much is drawn).
FLAT_PLANE_HALF_M: float = 100.0


def _check_difficulty(difficulty: float) -> float:
    difficulty = float(difficulty)
    if not 0.0 <= difficulty <= 1.0:
        raise ValueError(f"difficulty must be in [0, 1], got {difficulty}")
    return difficulty


class Terrain:
    """Flat plane or tiled Perlin heightfield; immutable after construction.

    Build with ``Terrain.from_config`` or ``Terrain.flat``. All queries are pure functions of
    their arguments (the difficulty is an argument, not state), so one ``Terrain`` serves all
    environments and all difficulties.
    """

    __slots__ = (
        "kind",
        "size_m",
        "rows",
        "cols",
        "nx",
        "ny",
        "dx_m",
        "dy_m",
        "_unit_m",
        "interior_half_m",
    )

    def __init__(
        self,
        kind: str,
        size_m: float,
        rows: int,
        cols: int,
        unit_heights_m: np.ndarray | None,
        interior_half_m: float | None = None,
    ) -> None:
        if kind not in ("flat", "perlin"):
            raise ValueError(f"kind must be 'flat' or 'perlin', got {kind!r}")
        if int(rows) < 1 or int(cols) < 1:
            raise ValueError(f"rows and cols must be >= 1, got {rows}, {cols}")
        if not size_m > 0.0:
            raise ValueError(f"size_m must be > 0, got {size_m}")
        set_ = object.__setattr__
        set_(self, "kind", kind)
        set_(self, "size_m", float(size_m))
        set_(self, "rows", int(rows))
        set_(self, "cols", int(cols))
        # Half side of the central square that the edge fade leaves untouched.
        set_(
            self,
            "interior_half_m",
            0.5 * self.size_m if interior_half_m is None else float(interior_half_m),
        )
        if kind == "perlin":
            unit = np.array(unit_heights_m, dtype=float)
            if unit.ndim != 2 or min(unit.shape) < 2:
                raise ValueError(f"unit heights must be (ny >= 2, nx >= 2), got {unit.shape}")
            unit.setflags(write=False)
            set_(self, "ny", unit.shape[0])
            set_(self, "nx", unit.shape[1])
            set_(self, "dx_m", self.size_m / (self.nx - 1))
            set_(self, "dy_m", self.size_m / (self.ny - 1))
            set_(self, "_unit_m", unit)
        else:
            for name in ("nx", "ny", "dx_m", "dy_m", "_unit_m"):
                set_(self, name, None)

    def __setattr__(self, name, value):
        raise AttributeError("Terrain is immutable")

    # ------------------------------------------------------------------ construction
    @classmethod
    def flat(cls, size_m: float = 24.0, rows: int = 1, cols: int = 1) -> Terrain:
        """Flat ground at z = 0; ``size_m``, ``rows``, ``cols`` only place the spawn points."""
        return cls("flat", size_m, rows, cols, None)

    @classmethod
    def from_config(
        cls,
        terrain_cfg,
        seed: int = 0,
        rows: int = 1,
        cols: int = 1,
        blend_m: float | None = None,
        edge_flat_m: float | None = None,
        edge_fade_m: float | None = None,
    ) -> Terrain:
        """Terrain from a ``TerrainConfig`` (kind flat or perlin).

        The noise generator is seeded with ``terrain_cfg.seed + seed`` (the run seed offsets
        the terrain seed). The grid has ``round(size_m / resolution_m) + 1`` vertices per side,
        so the cell size is ``resolution_m`` whenever it divides ``size_m``. ``blend_m`` is the
        width of the amplitude transition across row borders (default: a quarter of a tile
        row's depth along y). ``edge_flat_m`` and ``edge_fade_m`` set the edge band (module
        docstring; defaults a twelfth and a third of the smaller tile side, 0.5 m and 2 m on
        6 m tiles, so every tile centre lies in the untouched field). With
        ``terrain_cfg.uniform_amplitude`` the amplitude factor is 1 everywhere instead of the
        rows' (r + 1) / rows.
        """
        kind = option_value(terrain_cfg.kind)
        size_m = float(terrain_cfg.size_m)
        if kind == "flat":
            return cls.flat(size_m, rows, cols)
        if kind != "perlin":
            raise ValueError(f"unknown terrain kind {kind!r}")
        if not terrain_cfg.resolution_m > 0.0:
            raise ValueError(f"resolution_m must be > 0, got {terrain_cfg.resolution_m}")
        if not terrain_cfg.max_height_m >= 0.0:
            raise ValueError(f"max_height_m must be >= 0, got {terrain_cfg.max_height_m}")
        n = max(2, int(round(size_m / terrain_cfg.resolution_m)) + 1)
        spacing_m = size_m / (n - 1)
        rng = np.random.default_rng(int(terrain_cfg.seed) + int(seed))
        noise = perlin_heightmap(
            n, n, spacing_m, float(terrain_cfg.wavelength_m), int(terrain_cfg.octaves), rng
        )
        y_m = -0.5 * size_m + np.arange(n) * spacing_m
        if getattr(terrain_cfg, "uniform_amplitude", False):
            amplitude = np.ones(n)
        else:
            amplitude = row_amplitude_map(y_m, size_m, int(rows), blend_m)
        scaled = amplitude[:, None] * noise
        tile_m = size_m / max(int(rows), int(cols))
        flat_m = tile_m / 12.0 if edge_flat_m is None else float(edge_flat_m)
        fade_m = tile_m / 3.0 if edge_fade_m is None else float(edge_fade_m)
        w = edge_weight(y_m, size_m, flat_m, fade_m)  # the grid is square: same along x
        unit_m = float(terrain_cfg.max_height_m) * (scaled - scaled.min()) * w[:, None] * w[None, :]
        return cls(
            "perlin", size_m, rows, cols, unit_m, interior_half_m=0.5 * size_m - flat_m - fade_m
        )

    # ------------------------------------------------------------------ tiles
    def _tile_rc(self, env_ids) -> tuple[np.ndarray, np.ndarray]:
        k = np.asarray(env_ids, dtype=np.int64) % (self.rows * self.cols)
        return k // self.cols, k % self.cols

    def spawn_xy(self, env_ids) -> np.ndarray:
        """(n, 2) world x, y (m) of the centre of each environment's tile."""
        r, c = self._tile_rc(np.atleast_1d(env_ids))
        x_m = -0.5 * self.size_m + (c + 0.5) * self.size_m / self.cols
        y_m = -0.5 * self.size_m + (r + 0.5) * self.size_m / self.rows
        return np.stack([x_m, y_m], axis=-1).astype(float)

    def tile_difficulty_factor(self, env_ids) -> np.ndarray:
        """Amplitude factor (r + 1) / rows of each environment's tile (shape of env_ids);
        not meaningful for a terrain built with ``uniform_amplitude`` (factor 1 everywhere)."""
        r, _ = self._tile_rc(env_ids)
        return (r + 1.0) / self.rows

    # ------------------------------------------------------------------ heights
    def heights_m(self, difficulty: float) -> np.ndarray:
        """(ny, nx) world z (m) of the heightfield vertices at ``difficulty`` in [0, 1].

        Minimum exactly 0; all zero at difficulty 0. Raises for the flat terrain (no grid).
        """
        difficulty = _check_difficulty(difficulty)
        if self.kind == "flat":
            raise ValueError("the flat terrain has no heightfield")
        return difficulty * self._unit_m

    @staticmethod
    def z_top_m(heights_m: np.ndarray) -> float:
        """MuJoCo hfield size[2] for these heights: their maximum, or Z_TOP_EPS_M if all zero."""
        top = float(np.max(heights_m))
        return top if top > 0.0 else Z_TOP_EPS_M

    def add_to_spec(self, spec: mujoco.MjSpec, difficulty: float, name: str = "terrain"):
        """Add the ground to ``spec``'s worldbody and return the new geom.

        Perlin: an hfield asset ``name`` (nrow = ny, ncol = nx, size
        ``[size_m/2, size_m/2, z_top_m, BASE_M]``, userdata ``heights / z_top_m``) and an hfield
        geom ``name`` at the world origin, then four box geoms ``name_edge_*`` (top at z = 0,
        ``BASE_M`` thick) ringing it out to ``EDGE_RING_M`` past its border. Flat: a plane
        geom ``name`` at z = 0. Every geom added is ground; the caller sets their collision
        flags.
        """
        difficulty = _check_difficulty(difficulty)
        if self.kind == "flat":
            return spec.worldbody.add_geom(
                name=name,
                type=mujoco.mjtGeom.mjGEOM_PLANE,
                size=[FLAT_PLANE_HALF_M, FLAT_PLANE_HALF_M, 1.0],
            )
        heights = self.heights_m(difficulty)
        z_top = self.z_top_m(heights)
        spec.add_hfield(
            name=name,
            nrow=self.ny,
            ncol=self.nx,
            size=[0.5 * self.size_m, 0.5 * self.size_m, z_top, BASE_M],
            userdata=(heights / z_top).ravel().tolist(),
        )
        field = spec.worldbody.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=name, pos=[0.0, 0.0, 0.0]
        )
        half, ring = 0.5 * self.size_m, EDGE_RING_M
        # x sides span the corners; y sides fit between them. Tops at z = 0, no overlap
        # with the field's top surface.
        for side, pos, size in (
            ("x_minus", [-(half + 0.5 * ring), 0.0], [0.5 * ring, half + ring]),
            ("x_plus", [half + 0.5 * ring, 0.0], [0.5 * ring, half + ring]),
            ("y_minus", [0.0, -(half + 0.5 * ring)], [half, 0.5 * ring]),
            ("y_plus", [0.0, half + 0.5 * ring], [half, 0.5 * ring]),
        ):
            spec.worldbody.add_geom(
                name=f"{name}_edge_{side}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=[*pos, -0.5 * BASE_M],
                size=[*size, 0.5 * BASE_M],
            )
        return field

    def height_and_normal(self, x_m, y_m, difficulty: float) -> tuple[np.ndarray, np.ndarray]:
        """Ground height (m) and unit upward normal at world points (x_m, y_m).

        Vectorised over any broadcastable shape S: returns ``z_m`` of shape S and ``normal`` of
        shape S + (3,), world frame, z up, ``normal[..., 2] > 0``. The surface is MuJoCo's
        triangulated heightfield (module docstring): linear on each of the two triangles of a
        cell, the normal being that triangle's. On a shared edge both triangles give the same
        height and the normal is one of theirs (the ``s >= t`` half's on a diagonal). Points
        outside the field are clamped to its border in x and y (height and normal of the
        nearest border point): for a field from ``from_config`` that is z = 0 and a vertical
        normal, the top of MuJoCo's edge ring there. Flat terrain: z = 0, normal (0, 0, 1).
        """
        difficulty = _check_difficulty(difficulty)
        x_m = np.asarray(x_m, dtype=float)
        y_m = np.asarray(y_m, dtype=float)
        if x_m.shape != y_m.shape:
            x_m, y_m = np.broadcast_arrays(x_m, y_m)
        if self.kind == "flat":
            normal = np.zeros(x_m.shape + (3,))
            normal[..., 2] = 1.0
            return np.zeros(x_m.shape), normal
        return _query_triangulated(
            self._unit_m, self.size_m, self.dx_m, self.dy_m, x_m, y_m, difficulty
        )


def row_amplitude_map(y_m: np.ndarray, size_m: float, rows: int, blend_m: float | None = None):
    """Amplitude factor a(y) of the tile rows at world y (m), field centred at y = 0.

    Row r (from -y) has factor (r + 1) / rows in its interior; across each interior border the
    factor rises by 1 / rows along a quintic smoothstep of width ``blend_m`` (default a quarter
    of a row's depth) centred on the border, so a(y) is C2 and flat at every row centre.
    """
    depth_m = size_m / rows
    blend_m = 0.25 * depth_m if blend_m is None else float(blend_m)
    if not 0.0 < blend_m < depth_m:
        raise ValueError(f"blend_m must be in (0, row depth {depth_m}), got {blend_m}")
    y_m = np.asarray(y_m, dtype=float)
    amplitude = np.full(y_m.shape, 1.0 / rows)
    for border in range(1, rows):
        y_border_m = -0.5 * size_m + border * depth_m
        t = np.clip((y_m - y_border_m) / blend_m + 0.5, 0.0, 1.0)
        amplitude += quintic_fade(t) / rows
    return amplitude


def edge_weight(coord_m: np.ndarray, size_m: float, flat_m: float, fade_m: float) -> np.ndarray:
    """Edge fade factor w at world coordinates ``coord_m`` (m) of a field centred at 0.

    0 within ``flat_m`` of the border (|coord| >= size_m / 2 - flat_m), 1 farther in than
    ``flat_m + fade_m``, a quintic smoothstep between (so w is C2 and its slope is at most
    15 / (8 fade_m)).
    """
    if not (flat_m >= 0.0 and fade_m > 0.0 and flat_m + fade_m < 0.5 * size_m):
        raise ValueError(
            f"edge band must have flat_m >= 0, fade_m > 0 and flat_m + fade_m < "
            f"size_m / 2 = {0.5 * size_m}, got {flat_m}, {fade_m}"
        )
    inside_m = 0.5 * size_m - np.abs(np.asarray(coord_m, dtype=float))
    return quintic_fade(np.clip((inside_m - flat_m) / fade_m, 0.0, 1.0))


def _query_triangulated(unit_m, size_m, dx_m, dy_m, x_m, y_m, difficulty):
    """Height and normal on the triangulated grid ``difficulty * unit_m`` (see Terrain)."""
    shape = x_m.shape
    z_m = np.empty(shape)
    normal = np.empty(shape + (3,))
    _triangulated_kernel(
        unit_m,
        0.5 * size_m,
        1.0 / dx_m,
        1.0 / dy_m,
        difficulty,
        np.ascontiguousarray(x_m).reshape(-1),
        np.ascontiguousarray(y_m).reshape(-1),
        z_m.reshape(-1),
        normal.reshape(-1, 3),
    )
    return z_m, normal


@numba.njit(cache=True, nogil=True)
def _triangulated_kernel(unit_m, half_m, inv_dx_m, inv_dy_m, difficulty, x_m, y_m, z_m, normal):
    # Single-threaded on purpose: ~1000 points take microseconds, less than a thread start.
    ny, nx = unit_m.shape
    u_max, v_max = nx - 1.0, ny - 1.0
    slope_x, slope_y = difficulty * inv_dx_m, difficulty * inv_dy_m
    for p in range(x_m.shape[0]):
        u = min(max((x_m[p] + half_m) * inv_dx_m, 0.0), u_max)
        v = min(max((y_m[p] + half_m) * inv_dy_m, 0.0), v_max)
        i = min(int(u), nx - 2)
        j = min(int(v), ny - 2)
        s = u - i
        t = v - j
        h00 = unit_m[j, i]
        h11 = unit_m[j + 1, i + 1]
        if t > s:  # triangle (j, i), (j+1, i), (j+1, i+1)
            h_side = unit_m[j + 1, i]
            dh_ds = h11 - h_side
            dh_dt = h_side - h00
        else:  # triangle (j, i), (j, i+1), (j+1, i+1)
            h_side = unit_m[j, i + 1]
            dh_ds = h_side - h00
            dh_dt = h11 - h_side
        z_m[p] = difficulty * (h00 + s * dh_ds + t * dh_dt)
        grad_x = slope_x * dh_ds
        grad_y = slope_y * dh_dt
        inv_norm = 1.0 / np.sqrt(1.0 + grad_x * grad_x + grad_y * grad_y)
        normal[p, 0] = -grad_x * inv_norm
        normal[p, 1] = -grad_y * inv_norm
        normal[p, 2] = inv_norm
