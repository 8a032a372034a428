"""Terrain families with a height knob: the obstacle kinds of the ladder.

``generate_family_terrain(kind, height, seed)`` draws one terrain of a kind whose obstacle
height is ``height`` [m]: its highest box top is exactly ``height``.  The kinds follow the
boards of DARPA's Learning Locomotion programme, at the scale of this robot:

- ``mesa``: one step up, a flat top, one step down, across the whole width;
- ``stairs``: a flight up to ``height`` and down again, risers of ``height / 2``;
- ``stepfield``: a grid of cells with random heights up to ``height``;
- ``rocks``: scattered blocks from 40 % of ``height`` up to ``height``;
- ``gaps``: platforms of ``height`` across the width, with gaps down to the ground;
- ``stones``: a field of stepping stones of ``height``, gaps to the ground between them.

Every family terrain starts at (0, 0) facing +x on flat ground (nothing within 0.4 m of the
start), keeps its obstacles in x in [0.4, 1.35] and ends at the goal line x = GOAL_X: the
robot walks onto the obstacles, over them and off them.  The same (kind, height, seed)
gives the same terrain.

Across the heading the obstacles span y in [-half_width, half_width].  The ladder's and
``footdrake terrain generate``'s terrains span FAMILY_HALF_WIDTH (1.5 m to each side), so
that a walk cannot pass round the end of a mesa: turned to meet risers at an angle
(planning/crossing.py) or heading round high steps (planning/heading.py), robots walked
round 1 m wide strips 0.65-1.2 m off the centre line instead of climbing.  The layout
within TRAINING_HALF_WIDTH (0.5 m) of the centre line is the same at every width: the
wider terrain draws its outer stones, cells and rocks after the inner ones.  The bundled
training terrains keep 0.5 m (their demonstrations and model were made on them).

Seeds: the training set uses seeds below ``LADDER_SEED_BASE``; the ladder
(``footdrake ladder``) generates from ``LADDER_SEED_BASE`` up, so it never walks a terrain
the demonstrations saw.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from footdrake.errors import InputError
from footdrake.robot.model import SHANK_LENGTH, THIGH_LENGTH
from footdrake.terrain.layout import grid_terrain, round_mm, slab
from footdrake.terrain.terrain import Box, Terrain

FAMILY_KINDS: tuple[str, ...] = ("mesa", "stairs", "stepfield", "rocks", "gaps", "stones")
"""The kinds with a height knob, in the ladder's order."""
MAX_FAMILY_HEIGHT = THIGH_LENGTH + SHANK_LENGTH
"""Highest obstacle a family terrain may have [m]: the leg's length (13 cm).  Beyond it a
foot cannot reach the top even with the body on the ground."""
LADDER_SEED_BASE = 1000
"""The ladder's terrains are generated from seeds >= this; training uses seeds below it."""
START = (0.0, 0.0)
GOAL_X = 1.6
X_FIRST = 0.40
"""Nearest obstacle edge to the start [m]: the standing robot's feet are at |x| <= 0.16."""
X_LAST = 1.35
TRAINING_HALF_WIDTH = 0.5
"""Half the width of the training set's family terrains, and of every terrain's inner
layout [m]."""
FAMILY_HALF_WIDTH = 1.5
"""Half the width of the ladder's family terrains [m]: from the start, the way round the
end of a strip this wide turns 1.2 rad or more off the goal's direction."""


def check_family_height(height: float, source: str = "--height") -> float:
    """``height`` as a float in (0, MAX_FAMILY_HEIGHT]; else an InputError naming ``source``."""
    try:
        h = float(height)
    except (TypeError, ValueError):
        raise InputError(source, str(height), "not a number") from None
    if not (0.0 < h <= MAX_FAMILY_HEIGHT + 1e-12):
        raise InputError(source, str(height),
                         f"must be in (0, {MAX_FAMILY_HEIGHT:g}] m: above 0, and within the "
                         f"leg's reach ({MAX_FAMILY_HEIGHT * 100:.0f} cm)")
    return h


def height_label(height: float) -> str:
    """The height in a terrain's name: ``8cm``, ``7.5cm``."""
    return f"{float(height) * 100:.1f}".rstrip("0").rstrip(".") + "cm"


def family_terrain_name(kind: str, height: float, seed: int) -> str:
    """``<kind>_<height>_s<seed>``, e.g. ``mesa_8cm_s1003``."""
    return f"{kind}_{height_label(height)}_s{int(seed)}"


def _gen_mesa(rng: np.random.Generator, h: float, w: float) -> tuple[tuple[Box, ...], str]:
    x0 = rng.uniform(X_FIRST, 0.5)
    top = rng.uniform(0.45, 0.65)
    return (slab(x0, x0 + top, -w, w, h),), f"a mesa with a {top:.2f} m top"


def _gen_stairs(rng: np.random.Generator, h: float, w: float) -> tuple[tuple[Box, ...], str]:
    x = rng.uniform(X_FIRST, 0.46)
    boxes = []
    # Up to h/2, up to h (the landing, deeper), down to h/2, down to the ground.
    for level, depth in ((0.5 * h, rng.uniform(0.20, 0.26)), (h, rng.uniform(0.24, 0.32)),
                         (0.5 * h, rng.uniform(0.20, 0.26))):
        boxes.append(slab(x, x + depth, -w, w, level))
        x += depth
    return tuple(boxes), "a flight of stairs up and down, risers of half the height"


def _gen_stepfield(rng: np.random.Generator, h: float,
                   w: float) -> tuple[tuple[Box, ...], str, dict]:
    r = float(np.round(rng.uniform(0.10, 0.14), 3))
    x0 = rng.uniform(X_FIRST, 0.46)
    nx = max(int((X_LAST - x0) / r), 2)
    ny = int(2 * TRAINING_HALF_WIDTH / r)
    heights = round_mm(rng.uniform(0.0, h, size=(ny, nx)))
    heights.flat[int(rng.integers(heights.size))] = h  # the obstacle height, exactly
    # The outer rows, k on each side, drawn after the inner field.
    k = int((w - TRAINING_HALF_WIDTH) / r + 1e-9)
    outer = round_mm(rng.uniform(0.0, h, size=(2 * k, nx)))
    heights = np.concatenate([outer[:k], heights, outer[k:]])
    # The inner rows' origin as at 0.5 m, rounded first: their cells do not move.
    hm = {"origin": [round(x0 + r / 2, 4), round(round(-(ny - 1) * r / 2, 4) - k * r, 4)],
          "resolution": r, "heights": heights.tolist()}
    return (), f"a step field of {r * 100:.1f} cm cells", hm


def _rock(rng: np.random.Generator, h: float, y_lo: float, y_hi: float, side: float = 1.0,
          top: float | None = None) -> Box:
    """A block 8-22 cm wide within x in [X_FIRST, X_LAST] and y in side * [y_lo, y_hi], its
    top ``top`` or drawn from 40 % of ``h`` up to ``h``."""
    sx, sy = rng.uniform(0.08, 0.22, size=2)
    cx = rng.uniform(X_FIRST + sx / 2, X_LAST - sx / 2)
    cy = side * rng.uniform(y_lo + sy / 2, y_hi - sy / 2)
    if top is None:
        top = float(round_mm(rng.uniform(0.4 * h, h)))
    return slab(cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2, top)


def _gen_rocks(rng: np.random.Generator, h: float, w: float) -> tuple[tuple[Box, ...], str]:
    n = int(rng.integers(6, 13))
    boxes = [_rock(rng, h, -TRAINING_HALF_WIDTH, TRAINING_HALF_WIDTH, top=h if i == 0 else None)
             for i in range(n)]
    # As many again per 1 m of width on either side, drawn after the inner blocks.
    n_outer = int(round(n * (w - TRAINING_HALF_WIDTH) / (2 * TRAINING_HALF_WIDTH))) * 2
    boxes += [_rock(rng, h, TRAINING_HALF_WIDTH, w, side=1 if i % 2 else -1)
              for i in range(n_outer)]
    return tuple(boxes), f"{len(boxes)} scattered blocks"


def _gen_gaps(rng: np.random.Generator, h: float, w: float) -> tuple[tuple[Box, ...], str]:
    x = rng.uniform(X_FIRST, 0.46)
    boxes = []
    while x < X_LAST - 0.12:
        x1 = min(x + rng.uniform(0.16, 0.30), X_LAST)
        boxes.append(slab(x, x1, -w, w, h))
        x = x1 + rng.uniform(0.04, 0.10)
    return tuple(boxes), f"{len(boxes)} platforms with gaps between them"


def _stone(rng: np.random.Generator, h: float, cx: float, cy: float, size: float) -> Box:
    jx, jy = rng.uniform(-0.01, 0.01, size=2)
    top = float(round_mm(h * rng.uniform(0.9, 1.0)))
    return slab(cx + jx - size / 2, cx + jx + size / 2, cy + jy - size / 2, cy + jy + size / 2,
                top)


def _gen_stones(rng: np.random.Generator, h: float, w: float) -> tuple[tuple[Box, ...], str]:
    pitch = rng.uniform(0.11, 0.14)
    size = rng.uniform(0.075, 0.09)
    xs = np.arange(X_FIRST + size / 2 + 0.01, X_LAST - size / 2, pitch)
    ys = np.arange(-0.42, 0.42 + 1e-9, pitch)
    ys = ys - ys.mean()
    boxes = [_stone(rng, h, cx, cy, size) for cx in xs for cy in ys]
    # One stone at the obstacle height exactly.
    b = boxes[int(rng.integers(len(boxes)))]
    boxes[boxes.index(b)] = Box((b.center[0], b.center[1], round(0.5 * h, 4)),
                                (b.size[0], b.size[1], round(h, 4)))
    # The outer rows, on the same pitch, drawn after the inner field.
    k = int((w - size / 2 - 0.01 - ys[-1]) / pitch + 1e-9)
    outer = ys[-1] + pitch * np.arange(1, k + 1)
    boxes += [_stone(rng, h, cx, side * cy, size) for cx in xs for cy in outer
              for side in (-1, 1)]
    gap = pitch - size
    return tuple(boxes), f"{len(boxes)} stepping stones {size * 100:.1f} cm wide, " \
                         f"{gap * 100:.1f} cm apart"


_GENERATORS: dict[str, Callable] = {
    "mesa": _gen_mesa, "stairs": _gen_stairs, "stepfield": _gen_stepfield,
    "rocks": _gen_rocks, "gaps": _gen_gaps, "stones": _gen_stones,
}


def generate_family_terrain(kind: str, height: float, seed: int, name: str | None = None,
                            half_width: float = FAMILY_HALF_WIDTH) -> Terrain:
    """A terrain of ``kind`` (one of FAMILY_KINDS) whose highest box top is ``height``, its
    obstacles spanning y in [-half_width, half_width] (at least TRAINING_HALF_WIDTH).

    Deterministic for a (kind, height, seed, half_width).  ``name`` defaults to
    ``family_terrain_name(kind, height, seed)``.  A bad kind, height or seed is an
    InputError naming ``kind``, ``--height`` or ``--seed``.
    """
    if not half_width >= TRAINING_HALF_WIDTH:
        raise ValueError(f"half_width {half_width!r} must be at least {TRAINING_HALF_WIDTH} m")
    if kind not in _GENERATORS:
        raise InputError("kind", str(kind),
                         f"unknown terrain kind; kinds with a height: {', '.join(FAMILY_KINDS)}")
    h = check_family_height(height)
    seed = int(seed)
    if seed < 0:
        raise InputError("--seed", str(seed), "must be >= 0")
    # Each kind has its own stream; the height is part of the seed, so two heights of one
    # seed are two layouts (the ladder's cells are independent samples).
    rng = np.random.default_rng([0xFA311E, FAMILY_KINDS.index(kind), seed,
                                 int(round(h * 1e4))])
    made = _GENERATORS[kind](rng, h, float(half_width))
    name = name or family_terrain_name(kind, h, seed)
    description = f"{kind}, obstacles {h * 100:g} cm high (seed {seed}): {made[1]}."
    goal = (GOAL_X, 0.0)
    if len(made) == 3:
        hm = made[2]
        return grid_terrain(name, description, START, goal, hm["origin"], hm["resolution"],
                            hm["heights"], made[0])
    return Terrain(name, START, goal, made[0], description)
