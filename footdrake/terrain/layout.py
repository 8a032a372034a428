"""Building blocks of generated and built-in terrains: slabs and height grids."""

from __future__ import annotations

import numpy as np

from footdrake.terrain.io import EXTRAS_HEIGHTMAP, heightmap_to_boxes
from footdrake.terrain.terrain import Box, Terrain


def slab(x0: float, x1: float, y0: float, y1: float, h: float) -> Box:
    """A box from z = 0 to h over [x0, x1] x [y0, y1], coordinates rounded to 0.1 mm."""
    r = lambda v: round(float(v), 4)  # noqa: E731 - tiny local formatter
    return Box(center=(r(0.5 * (x0 + x1)), r(0.5 * (y0 + y1)), r(0.5 * h)),
               size=(r(x1 - x0), r(y1 - y0), r(h)))


def grid_terrain(name: str, description: str, start: tuple[float, float],
                 goal: tuple[float, float], origin: tuple[float, float], resolution: float,
                 heights, extra_boxes: tuple[Box, ...] = ()) -> Terrain:
    """A terrain described by a height grid (kept in extras, so files carry the grid)."""
    hm = {"origin": [float(origin[0]), float(origin[1])], "resolution": float(resolution),
          "heights": [[float(v) for v in row] for row in heights]}
    boxes = tuple(extra_boxes) + heightmap_to_boxes(hm["origin"], hm["resolution"],
                                                    np.array(hm["heights"], float))
    return Terrain(name=name, start=start, goal=goal, boxes=boxes, description=description,
                   extras={EXTRAS_HEIGHTMAP: hm})


def round_mm(v) -> np.ndarray:
    """Rounded to whole millimetres."""
    return np.round(np.asarray(v, float), 3)
