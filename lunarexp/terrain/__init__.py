"""Ground geometry: Perlin noise and the tiled heightfield (or flat plane) shared by all envs."""

from lunarexp.terrain.heightfield import Terrain, row_amplitude_map
from lunarexp.terrain.perlin import perlin_heightmap, perlin_noise

__all__ = ["Terrain", "perlin_heightmap", "perlin_noise", "row_amplitude_map"]
