"""The perceived terrain: a regular height grid, all that a planner may know of the world.

This is the narrow seam between perception and planning (as towr's HeightMap): planners,
features and templates query heights through it and never see the Terrain's boxes.
"""


from dataclasses import dataclass

import numpy as np

from footdrake.errors import check_ranges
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


MAP_MARGIN = 0.4
"""How far [m] a perceived map extends beyond the terrain's start, goal and boxes."""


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
        margin: float = MAP_MARGIN,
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
        padded = np.pad(np.asarray(self.heights, float), 1).ravel()
        padded.setflags(write=False)
        object.__setattr__(self, "_padded", padded)
        # Quantities derived from the grid alone, made on first use (see derived).
        object.__setattr__(self, "_derived", {})

    def cell_index(self, xy: np.ndarray) -> np.ndarray:
        """Indices (..., 2) (ix, iy) of the cells nearest points xy (..., 2), unclipped, as
        floats with whole values."""
        return np.rint((np.asarray(xy, float) - self.origin) / self.resolution)

    def cell_heights(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """Heights of cells (ix, iy) (integer-valued cell indices, broadcast against each
        other); 0 outside the grid."""
        return self._padded[self.padded_index(ix, iy)]

    def padded_index(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """Flat indices of cells (ix, iy) (integer-valued, broadcast against each other) into
        the padded grid, ``padded_heights`` or any layer of its shape, raveled; a cell
        outside it reads the ring's nearest cell.  One coordinate at a time: a (..., 2)
        layout (an inner loop of length 2) costs more than the arithmetic on these small
        arrays."""
        ny, nx = self.heights.shape
        ix = np.maximum(np.minimum(ix, nx), -1)
        iy = np.maximum(np.minimum(iy, ny), -1)
        flat = iy * (nx + 2) + ix
        flat += nx + 3
        return flat.astype(np.intp)

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """Height at points ``xy`` (..., 2), from the nearest cell (keeps step edges sharp)."""
        xy = np.asarray(xy, float)
        return self.heights_at(xy[..., 0], xy[..., 1])

    def heights_at(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """height_at for the points' coordinates given as two arrays of one shape (callers
        that have them apart need not stack them)."""
        # cell_index, one coordinate at a time (the same arithmetic, so the same cells).
        ix = np.rint((x - self.origin[0]) / self.resolution)
        iy = np.rint((y - self.origin[1]) / self.resolution)
        return self._padded[self.padded_index(ix, iy)]

    def patch(self, center_xy: np.ndarray, size: float, n: int) -> np.ndarray:
        """Heights on an n x n grid of side ``size`` centred at each of ``center_xy`` (..., 2).

        Returns (..., n, n), rows along y, columns along x.  When the patch's sample spacing
        is a whole number of cells and n is odd (the templates' 1 and 2 cm patches on the
        1 cm map), the samples are the cell nearest the centre and the cells at whole-cell
        offsets from it: the patch is aligned with the map's grid, and gathering cells
        costs a fraction of a look-up per sample.  Otherwise each sample is looked up.
        """
        return self.patches(center_xy, (size,), n)[..., 0, :, :]

    def patches(self, center_xy: np.ndarray, sizes, n: int) -> np.ndarray:
        """``patch`` at several sizes at once: (..., len(sizes), n, n)."""
        steps = [size / max(n - 1, 1) / self.resolution for size in sizes]
        whole = [round(st) for st in steps]
        aligned = all(k >= 1 and abs(st - k) < 1e-9 for st, k in zip(steps, whole, strict=True))
        if n % 2 == 1 and aligned:
            c = self.cell_index(center_xy)
            offs = np.outer(whole, np.arange(n) - (n - 1) // 2)  # (sizes, n) in cells
            return self.cell_heights(c[..., None, None, None, 0] + offs[:, None, :],
                                     c[..., None, None, None, 1] + offs[:, :, None])
        center = np.asarray(center_xy, float)[..., None, None, None, :]
        return self.height_at(center + np.stack([patch_offsets(size, n) for size in sizes]))

    @property
    def padded_heights(self) -> np.ndarray:
        """(ny + 2, nx + 2) the grid inside a ring of zeros (the height outside), read-only."""
        ny, nx = self.heights.shape
        return self._padded.reshape(ny + 2, nx + 2)

    def derived(self, key, build):
        """A quantity that depends on the grid alone, ``build(self)``, computed on first use
        and kept with the map under ``key`` (a hashable naming the quantity and its
        parameters): the max-filtered maps, the step-edge layers of learning/features.py.
        Maps are immutable, so such a layer never goes stale."""
        if key not in self._derived:
            self._derived[key] = build(self)
        return self._derived[key]

    def max_filtered(self, radius: float) -> "HeightMap":
        """The map whose every cell holds the highest cell within ``radius`` of it (a disc of
        cell centres; 0 outside the grid), computed once per radius."""
        return self.derived(("max_filtered", round(float(radius), 12)),
                            lambda hm: hm._max_filter(radius))

    def _max_filter(self, radius: float) -> "HeightMap":
        from scipy import ndimage

        h = ndimage.maximum_filter(np.asarray(self.heights, float),
                                   footprint=self.disc_footprint(radius), mode="constant",
                                   cval=0.0)
        h.setflags(write=False)
        return HeightMap(self.origin, self.resolution, h)

    def disc_footprint(self, radius: float) -> np.ndarray:
        """(2k + 1, 2k + 1) bool, the cells whose centres lie within ``radius`` of a cell's
        centre (k = ceil(radius / resolution))."""
        k = max(int(np.ceil(radius / self.resolution)), 0)
        offs = np.arange(-k, k + 1) * self.resolution
        OX, OY = np.meshgrid(offs, offs)
        return OX**2 + OY**2 <= radius**2 + 1e-12

    def support_height(self, xy: np.ndarray, radius: float) -> np.ndarray:
        """Height a foot sphere of ``radius`` comes to rest at over ``xy`` (..., 2): the
        highest cell within ``radius`` of the nearest cell (a sphere lands on a step's
        corner before the ground next to it)."""
        return self.max_filtered(radius).height_at(xy)

    def max_along_segments(self, a_xy: np.ndarray, b_xy: np.ndarray, half_width: float,
                           samples: int = 16) -> np.ndarray:
        """Highest height within ``half_width`` of each segment a -> b (a, b: (..., 2),
        broadcast against each other): ``samples`` points along the segment on the map
        max-filtered over ``half_width`` (so the whole corridor counts, not only a few lines
        through it)."""
        a = np.asarray(a_xy, float)
        b = np.asarray(b_xy, float)
        dx = b[..., 0] - a[..., 0]
        dy = b[..., 1] - a[..., 1]
        # One coordinate at a time (see heights_at), (samples, ...) each: the samples along
        # the leading axis, so that the max over them runs over whole rows (a max over a
        # short last axis runs one loop per segment, several times slower).
        s = _fractions(samples).reshape((-1,) + (1,) * dx.ndim)
        x = a[..., 0] + s * dx
        y = a[..., 1] + s * dy
        return np.maximum.reduce(self.max_filtered(half_width).heights_at(x, y), axis=0)


_FRACTIONS: dict[int, np.ndarray] = {}


def _fractions(samples: int) -> np.ndarray:
    """(samples,) evenly spaced fractions 0 ... 1 along a segment, cached."""
    if samples not in _FRACTIONS:
        _FRACTIONS[samples] = np.linspace(0.0, 1.0, samples)
    return _FRACTIONS[samples]


@dataclass
class PerceptionConfig:
    """How the robot perceives terrain: grid resolution and Gaussian height noise."""

    resolution: float = 0.01
    """Side of a cell [m]."""
    noise_std: float = 0.002
    """Standard deviation of the Gaussian noise on each cell's height [m]."""

    def __post_init__(self):
        # Finer than 5 mm, a terrain of terrain.io.MAX_AREA would need a grid of over
        # 10 million cells per map layer.
        check_ranges(self, {"resolution": (0.005, 0.1), "noise_std": (0, 0.1)})

    def perceive(self, terrain: Terrain, seed: int | None) -> "HeightMap":
        """The perceived height map of ``terrain`` for a run's ``seed``."""
        return HeightMap.from_terrain(terrain, self.resolution, self.noise_std, seed)
