"""The perceived terrain: a regular height grid, all that a planner may know of the world.

This is the narrow seam between perception and planning (as towr's HeightMap): planners,
features and templates query heights through it and never see the Terrain's boxes.
"""


from dataclasses import dataclass

import numpy as np

from footdrake.terrain.terrain import Terrain

_OFFSETS: dict[tuple[float, int], np.ndarray] = {}


def patch_offsets(size: float, n: int) -> np.ndarray:
    """(n, n, 2) xy offsets of an n x n patch of side ``size`` (rows along y), cached."""
    key = (float(size), int(n))
    if key not in _OFFSETS:
        offs = (np.arange(n) - (n - 1) / 2) * (size / max(n - 1, 1))
        OX, OY = np.meshgrid(offs, offs)
        _OFFSETS[key] = np.stack([OX, OY], axis=-1)
    return _OFFSETS[key]


@dataclass(frozen=True, eq=False)
class HeightMap:
    """Heights on a grid: ``heights[iy, ix]`` is the height of the cell centred at
    ``origin + (ix, iy) * resolution``.  Outside the grid the height is 0 (the ground)."""

    origin: np.ndarray  # (2,) world xy of the centre of cell (0, 0)
    resolution: float
    heights: np.ndarray  # (ny, nx)

    @staticmethod
    def from_terrain(
        terrain: Terrain,
        resolution: float = 0.01,
        noise_std: float = 0.0,
        seed: int | None = None,
        margin: float = 0.4,
    ) -> "HeightMap":
        """Samples a terrain on a grid (cell centres), with optional Gaussian height noise.

        The noise models perception error; it is drawn from ``numpy.random.default_rng(seed)``
        so the same seed gives the same map.
        """
        lo, hi = terrain.bounds_xy(margin)
        nx = int(np.ceil((hi[0] - lo[0]) / resolution)) + 1
        ny = int(np.ceil((hi[1] - lo[1]) / resolution)) + 1
        xs = lo[0] + resolution * np.arange(nx)
        ys = lo[1] + resolution * np.arange(ny)
        X, Y = np.meshgrid(xs, ys)
        h = terrain.height_at(np.stack([X, Y], axis=-1))
        if noise_std > 0:
            h = h + np.random.default_rng(seed).normal(0.0, noise_std, size=h.shape)
        h.setflags(write=False)
        return HeightMap(origin=np.array(lo, float), resolution=float(resolution), heights=h)

    def __post_init__(self):
        # The nearest-cell look-up is the hot spot of every decision (tens of thousands of
        # queries).  On a copy of the grid padded with a ring of zeros (the height outside
        # the grid) it needs no mask and no second clip: about twice as fast.
        ny, nx = self.heights.shape
        padded = np.pad(np.asarray(self.heights, float), 1).ravel()
        padded.setflags(write=False)
        object.__setattr__(self, "_padded", padded)

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Height at points ``xy`` (..., 2), from the nearest cell (keeps step edges sharp)."""
        ny, nx = self.heights.shape
        f = (np.asarray(xy, float) - self.origin) / self.resolution
        ix = np.clip(np.rint(f[..., 0]), -1, nx).astype(np.intp) + 1
        iy = np.clip(np.rint(f[..., 1]), -1, ny).astype(np.intp) + 1
        return self._padded[iy * (nx + 2) + ix]

    def patch(self, center_xy: np.ndarray, size: float, n: int) -> np.ndarray:
        """Heights on an n x n grid of side ``size`` centred at each of ``center_xy`` (..., 2).

        Returns (..., n, n), rows along y, columns along x.
        """
        pts = np.asarray(center_xy, float)[..., None, None, :] + patch_offsets(size, n)
        return self.height_at(pts)

    def support_height(self, xy: np.ndarray, radius: float) -> np.ndarray:
        """Height a foot sphere of ``radius`` comes to rest at over ``xy`` (..., 2): the
        highest cell within ``radius`` (a sphere lands on a step's corner before the ground
        next to it)."""
        xy = np.asarray(xy, float)
        k = max(int(np.ceil(radius / self.resolution)), 0)
        offs = np.arange(-k, k + 1) * self.resolution
        OX, OY = np.meshgrid(offs, offs)
        keep = OX**2 + OY**2 <= radius**2 + 1e-12
        disc = np.stack([OX[keep], OY[keep]], -1)  # (m, 2)
        return self.height_at(xy[..., None, :] + disc).max(axis=-1)

    def max_along_segments(self, a_xy: np.ndarray, b_xy: np.ndarray, half_width: float,
                           samples: int = 16) -> np.ndarray:
        """Highest height within ``half_width`` of each segment a -> b (a, b: (..., 2)):
        the path itself and its two offsets sideways, ``samples`` points each."""
        a = np.asarray(a_xy, float)
        b = np.asarray(b_xy, float)
        s = np.linspace(0.0, 1.0, samples)
        pts = a[..., None, :] + s[:, None] * (b - a)[..., None, :]  # (..., samples, 2)
        d = b - a
        n = np.linalg.norm(d, axis=-1, keepdims=True)
        perp = np.stack([-d[..., 1], d[..., 0]], axis=-1) / np.maximum(n, 1e-9)
        off = perp[..., None, :] * half_width
        allpts = np.stack([pts, pts - off, pts + off], -3)  # (..., 3, samples, 2)
        return self.height_at(allpts).max(axis=(-2, -1))


@dataclass
class PerceptionConfig:
    """How the robot perceives terrain: grid resolution and Gaussian height noise."""

    resolution: float = 0.01
    noise_std: float = 0.002

    def perceive(self, terrain: Terrain, seed: int | None) -> "HeightMap":
        """The perceived height map of ``terrain`` for a run's ``seed``."""
        return HeightMap.from_terrain(terrain, self.resolution, self.noise_std, seed)
