"""Terrain files (``footdrake-terrain/1``, DESIGN.md section 2): parse, validate, save.

Every problem with a file raises InputError naming the file and the field (for example
``boxes[3].size``), so the command line reports it in one line.  An optional height grid
(``"heightmap"``) becomes boxes on load; the grid itself is kept in ``Terrain.extras`` so
that saving writes it back instead of its boxes.
"""

from __future__ import annotations

import copy
import json
import os
from typing import Any

import numpy as np

from footdrake.errors import InputError
from footdrake.io import (
    atomic_write_text,
    check_format,
    describe_json_value,
    is_finite_json_number,
    is_json_number,
    load_json,
)
from footdrake.terrain.heightmap import MAP_MARGIN
from footdrake.terrain.start import check_start
from footdrake.terrain.terrain import Box, Terrain

FORMAT = "footdrake-terrain/1"
_REQUIRED = ("format", "name", "start", "goal", "boxes")
_OPTIONAL = ("description", "heightmap")
_BOX_KEYS = ("center", "size")
_HEIGHTMAP_KEYS = ("origin", "resolution", "heights")
EXTRAS_HEIGHTMAP = "heightmap"
"""Key of ``Terrain.extras`` holding the original ``"heightmap"`` object of a file."""
MAX_HEIGHT = 10.0
"""Highest box top [m] (the robot stands 20 cm tall; a taller box is a wall either way)."""
MAX_AREA = 250.0
"""Largest area [m^2] of a terrain's perceived map: the xy bounding box of start, goal and
boxes, widened by heightmap.MAP_MARGIN on every side.  Each run perceives it as a grid of
1 cm cells (HeightMap); 250 m^2 is 2.5 million cells, some 20 MB per map layer, where a
terrain far larger would exhaust memory in the middle of a run.  A long, narrow course
(100 m x 1.6 m) fits."""
MAX_CELL = 50.0
"""Widest ``heightmap`` cell [m]."""


def _number(source: str, field: str, v: Any, *, positive: bool = False,
            nonnegative: bool = False, where: str = "") -> float:
    """A finite number (optionally > 0 or >= 0); ``where`` prefixes the message."""
    if not is_json_number(v):
        raise InputError(source, field, f"{where}expected a number, got {_describe(v)}")
    if not is_finite_json_number(v):
        raise InputError(source, field, f"{where}must be finite, got {v!r}")
    x = float(v)
    if positive and not x > 0:
        raise InputError(source, field, f"{where}must be > 0, got {v!r}")
    if nonnegative and not x >= 0:
        raise InputError(source, field, f"{where}must be >= 0, got {v!r}")
    return x


def _vector(source: str, field: str, v: Any, n: int, *, positive: bool = False) -> tuple:
    if not isinstance(v, list) or len(v) != n:
        raise InputError(source, field, f"expected a list of {n} numbers, got {_describe(v)}")
    return tuple(_number(source, field, x, positive=positive, where=f"element {i}: ")
                 for i, x in enumerate(v))


_describe = describe_json_value


def _check_keys(source: str, prefix: str, obj: dict, allowed: tuple[str, ...]) -> None:
    for key in obj:
        if key not in allowed:
            raise InputError(source, f"{prefix}{key}",
                             f"unknown key (allowed: {', '.join(allowed)})")


def heightmap_to_boxes(origin: tuple[float, float], resolution: float,
                       heights: np.ndarray) -> tuple[Box, ...]:
    """Boxes for a height grid: ``heights[iy, ix]`` is the height of the r x r cell centred
    at ``origin + (ix, iy) * r``; each cell with height > 0 is a column from z = 0, and runs
    of neighbouring equal-height cells along x merge into one box.  Rows come out in order
    of iy, runs in order of ix."""
    h = np.asarray(heights, float)
    r = float(resolution)
    x0, y0 = float(origin[0]), float(origin[1])
    boxes = []
    for iy in range(h.shape[0]):
        row = h[iy]
        # Run boundaries: where the height changes between neighbouring cells.
        change = np.flatnonzero(np.diff(row) != 0) + 1
        starts = np.concatenate([[0], change])
        ends = np.concatenate([change, [row.size]]) - 1
        for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
            z = float(row[a])
            if z <= 0:
                continue
            boxes.append(Box(center=(x0 + 0.5 * (a + b) * r, y0 + iy * r, 0.5 * z),
                             size=((b - a + 1) * r, r, z)))
    return tuple(boxes)


def _parse_heightmap(source: str, hm: Any) -> tuple[Box, ...]:
    if not isinstance(hm, dict):
        raise InputError(source, "heightmap", f"expected an object, got {_describe(hm)}")
    _check_keys(source, "heightmap.", hm, _HEIGHTMAP_KEYS)
    for key in _HEIGHTMAP_KEYS:
        if key not in hm:
            raise InputError(source, f"heightmap.{key}", "missing required field")
    origin = _vector(source, "heightmap.origin", hm["origin"], 2)
    r = _number(source, "heightmap.resolution", hm["resolution"], positive=True)
    # Bounded before the cells become boxes: far beyond the extent limits, the box
    # arithmetic itself would overflow.
    if r > MAX_CELL:
        raise InputError(source, "heightmap.resolution", f"at most {MAX_CELL:g} m, got {r!r}")
    for i, x in enumerate(origin):
        if abs(x) > 1e6:
            raise InputError(source, "heightmap.origin",
                             f"element {i}: at most 1e6 m from the world origin, got {x!r}")
    rows = hm["heights"]
    if not isinstance(rows, list) or not rows:
        raise InputError(source, "heightmap.heights",
                         f"expected a non-empty list of rows, got {_describe(rows)}")
    width = None
    for iy, row in enumerate(rows):
        field = f"heightmap.heights[{iy}]"
        if not isinstance(row, list) or not row:
            raise InputError(source, field,
                             f"expected a non-empty list of numbers, got {_describe(row)}")
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise InputError(source, field,
                             f"rows must have equal length: {len(row)} != {width} (row 0)")
        for ix, v in enumerate(row):
            if _number(source, f"{field}[{ix}]", v, nonnegative=True) > MAX_HEIGHT:
                raise InputError(source, f"{field}[{ix}]", f"at most {MAX_HEIGHT:g} m, got {v!r}")
    return heightmap_to_boxes(origin, r, np.array(rows, float))


def terrain_from_dict(d: Any, source: str) -> Terrain:
    """A Terrain from a parsed terrain document, validated as DESIGN.md section 2.

    Args:
      d: the parsed JSON document.
      source: the file name (or other origin) that errors name.

    Raises:
      InputError(source, field, message) for a wrong format, a missing or unknown key,
      a non-finite number, a non-positive size, a malformed height grid, start == goal,
      or a start whose standing stance is not on flat ground (terrain/start.py).
    """
    source = str(source)
    check_format(source, d, FORMAT)
    _check_keys(source, "", d, _REQUIRED + _OPTIONAL)
    for key in _REQUIRED:
        if key not in d:
            raise InputError(source, key, "missing required field")
    name = d["name"]
    if not isinstance(name, str) or not name.strip():
        raise InputError(source, "name", f"expected a non-empty string, got {_describe(name)}")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise InputError(source, "description", f"expected a string, got {_describe(description)}")
    start = _vector(source, "start", d["start"], 2)
    goal = _vector(source, "goal", d["goal"], 2)
    if start == goal:
        raise InputError(source, "goal", "must differ from start")
    raw_boxes = d["boxes"]
    if not isinstance(raw_boxes, list):
        raise InputError(source, "boxes", f"expected a list of boxes, got {_describe(raw_boxes)}")
    boxes = []
    for i, b in enumerate(raw_boxes):
        prefix = f"boxes[{i}]"
        if not isinstance(b, dict):
            raise InputError(source, prefix, f"expected an object, got {_describe(b)}")
        _check_keys(source, prefix + ".", b, _BOX_KEYS)
        for key in _BOX_KEYS:
            if key not in b:
                raise InputError(source, f"{prefix}.{key}", "missing required field")
        box = Box(center=_vector(source, f"{prefix}.center", b["center"], 3),
                  size=_vector(source, f"{prefix}.size", b["size"], 3, positive=True))
        if box.top > MAX_HEIGHT:
            part = "size" if box.size[2] > MAX_HEIGHT else "center"
            raise InputError(source, f"{prefix}.{part}",
                             f"the box's top is {box.top:.4g} m high; at most {MAX_HEIGHT:g} m")
        boxes.append(box)
    extras = {}
    fields = [f"boxes[{i}]" for i in range(len(boxes))]
    if "heightmap" in d:
        boxes.extend(_parse_heightmap(source, d["heightmap"]))
        fields += ["heightmap"] * (len(boxes) - len(fields))
        extras[EXTRAS_HEIGHTMAP] = copy.deepcopy(d["heightmap"])
    terrain = Terrain(name=name, start=start, goal=goal, boxes=tuple(boxes),
                      description=description, extras=extras)
    _check_extent(source, terrain, fields)
    check_start(terrain, source)
    return terrain


def _map_area(width: float, depth: float) -> float:
    """Area [m^2] of the perceived map of an xy extent ``width`` x ``depth`` (widened by
    MAP_MARGIN on every side), in Python floats: beyond 1e308 it is inf, with no numpy
    overflow warning."""
    return (float(width) + 2 * MAP_MARGIN) * (float(depth) + 2 * MAP_MARGIN)


def _check_extent(source: str, terrain: Terrain, fields: list[str]) -> None:
    """InputError unless the terrain's perceived map fits MAX_AREA; it names the field
    (``fields``: one per box) that reaches farthest from the start."""
    lo, hi = terrain.bounds_xy(0.0)  # the extent HeightMap.from_terrain widens by its margin
    span = hi - lo
    if _map_area(*span) <= MAX_AREA:
        return
    pts = [np.asarray(terrain.start, float), np.asarray(terrain.goal, float)]
    names = ["start", "goal"]
    for b, f in zip(terrain.boxes, fields, strict=True):
        if f != "heightmap":  # a box too large by itself, or one placed too far away
            f += ".center" if _map_area(*b.size[:2]) <= MAX_AREA else ".size"
        pts += [b.lower_xy, b.upper_xy]
        names += [f, f]
    field = names[int(np.abs(np.array(pts) - pts[0]).max(1).argmax())]
    raise InputError(source, field, f"the terrain would span {span[0]:.4g} m x {span[1]:.4g} m "
                     f"(start, goal and boxes), a map of over {MAX_AREA:g} m^2 with its "
                     f"{MAP_MARGIN:g} m margin")


def load_terrain(path: str | os.PathLike) -> Terrain:
    """Reads and validates a terrain file; every problem is an InputError naming the file."""
    return terrain_from_dict(load_json(path), str(path))


def _grid_boxes(terrain: Terrain) -> tuple[Box, ...] | None:
    """The boxes that came from the terrain's height grid, if it still ends with them."""
    hm = terrain.extras.get(EXTRAS_HEIGHTMAP) if terrain.extras else None
    if hm is None:
        return None
    grid = _parse_heightmap("(terrain extras)", hm)
    n = len(grid)
    if n <= len(terrain.boxes) and tuple(terrain.boxes[len(terrain.boxes) - n:]) == grid:
        return grid
    return None  # the boxes were edited since loading: save them all, drop the grid


def terrain_to_dict(terrain: Terrain) -> dict:
    """The terrain as a ``footdrake-terrain/1`` document (inverse of terrain_from_dict).

    A terrain loaded with a ``"heightmap"`` is written with that grid plus only the boxes
    that did not come from it.
    """
    grid = _grid_boxes(terrain)
    explicit = terrain.boxes[:len(terrain.boxes) - len(grid)] if grid is not None else terrain.boxes
    d: dict = {"format": FORMAT, "name": terrain.name}
    if terrain.description:
        d["description"] = terrain.description
    d["start"] = [float(v) for v in terrain.start]
    d["goal"] = [float(v) for v in terrain.goal]
    d["boxes"] = [{"center": [float(v) for v in b.center], "size": [float(v) for v in b.size]}
                  for b in explicit]
    if grid is not None:
        d["heightmap"] = copy.deepcopy(terrain.extras[EXTRAS_HEIGHTMAP])
    return d


def dumps_terrain(d: dict) -> str:
    """JSON text of a terrain document, one box and one height-grid row per line."""
    def j(v) -> str:
        return json.dumps(v, allow_nan=False)

    lines = ["{"]
    items = list(d.items())
    for k, (key, value) in enumerate(items):
        comma = "," if k < len(items) - 1 else ""
        if key == "boxes" and value:
            lines.append('  "boxes": [')
            lines += [f"    {j(b)}" + ("," if i < len(value) - 1 else "")
                      for i, b in enumerate(value)]
            lines.append(f"  ]{comma}")
        elif key == "heightmap" and isinstance(value, dict) and "heights" in value:
            lines.append('  "heightmap": {')
            for hk, hv in value.items():
                if hk != "heights":
                    lines.append(f"    {j(hk)}: {j(hv)},")
            rows = value["heights"]
            lines.append('    "heights": [')
            lines += [f"      {j(r)}" + ("," if i < len(rows) - 1 else "")
                      for i, r in enumerate(rows)]
            lines.append("    ]")
            lines.append(f"  }}{comma}")
        else:
            lines.append(f"  {j(key)}: {j(value)}{comma}")
    lines.append("}")
    return "\n".join(lines) + "\n"


def save_terrain(terrain: Terrain, path: str | os.PathLike) -> None:
    """Writes a terrain file atomically (never a half-written file)."""
    atomic_write_text(path, dumps_terrain(terrain_to_dict(terrain)))
