"""Built-in terrains: ``flat``, the paper's four unseen test terrains and the training set.

The test terrains ``terrain1`` ... ``terrain4`` (the paper's figure 3: step-like, difficulty
rising) are fixed literal data, so they never change.  Training terrains come from a
seeded generator whose layouts (step depths, cell sizes, height quantisation, block and
bar placement) are drawn differently from the test terrains, so demonstrations never see
a test terrain (tests/test_terrain.py checks it).

Shared geometry of every built-in terrain: the robot starts at (0, 0) facing +x and walks
2 m to the goal line x = 2; the ground is flat for at least 0.35 m around the start (the
standing robot's feet are at x in [-0.16, 0.16]); obstacles span y in about [-0.4, 0.4];
neighbouring heights differ by at most 4 cm (the leg is 13 cm, the body ~10.5 cm above the
feet, the swing foot clears the terrain by ~2.5 cm).
"""

from __future__ import annotations

import re

import numpy as np

from footdrake.errors import InputError
from footdrake.terrain.families import (
    FAMILY_KINDS,
    TRAINING_HALF_WIDTH,
    check_family_height,
    generate_family_terrain,
    height_label,
)
from footdrake.terrain.io import load_terrain
from footdrake.terrain.layout import grid_terrain, round_mm, slab
from footdrake.terrain.terrain import Box, Terrain

START = (0.0, 0.0)
GOAL = (2.0, 0.0)
MAX_NEIGHBOUR_STEP = 0.04
"""Largest height difference between neighbouring cells or boxes of a built-in terrain [m]."""
TRAINING_KINDS: tuple[str, ...] = ("stairs", "blocks", "stepfield", "bars")
_TRAINING_PER_KIND = 3
TEST_NAMES: tuple[str, ...] = ("terrain1", "terrain2", "terrain3", "terrain4")
ROUGH_NAMES: tuple[str, ...] = ("rough1", "rough2", "rough3", "rough4")
"""The rough test set: fixed terrains with 5-8 cm obstacles, never demonstrated on."""
UNSEEN_NAMES: tuple[str, ...] = TEST_NAMES + ROUGH_NAMES
"""Every built-in test terrain: never a demonstration terrain."""
TRAINING_FAMILY_TERRAINS: tuple[tuple[str, float, int], ...] = tuple(
    (kind, height, seed) for kind in FAMILY_KINDS
    for seed, height in enumerate((0.04, 0.07, 0.10)))
"""(kind, height, seed) of the training terrains of the height-knob families (seeds below
LADDER_SEED_BASE, so the ladder never walks one of them)."""


def _grid_terrain(name: str, description: str, origin: tuple[float, float], resolution: float,
                  heights, extra_boxes: tuple[Box, ...] = ()) -> Terrain:
    """A built-in terrain described by a height grid, from START toward GOAL."""
    return grid_terrain(name, description, START, GOAL, origin, resolution, heights,
                        extra_boxes)


# --- the four test terrains (fixed data; never change them) --------------------------------

def _terrain1() -> Terrain:
    w = 0.40
    boxes = (
        slab(0.45, 0.65, -w, w, 0.015),
        slab(0.85, 1.05, -w, 0.0, 0.020),
        slab(1.00, 1.20, 0.0, w, 0.015),
        slab(1.40, 1.60, -w, w, 0.020),
        slab(1.75, 1.90, -0.25, 0.15, 0.015),
    )
    return Terrain("terrain1", START, GOAL, boxes,
                   "Test terrain 1: a few low steps (1.5-2 cm) with flat ground between.")


def _terrain2() -> Terrain:
    w = 0.40
    boxes = (
        # Stairs up and down across the whole width.
        slab(0.40, 0.60, -w, w, 0.015),
        slab(0.60, 0.82, -w, w, 0.030),
        slab(0.82, 1.02, -w, w, 0.015),
        # Blocks, alternating sides.
        slab(1.22, 1.42, -w, -0.05, 0.025),
        slab(1.30, 1.50, 0.05, w, 0.020),
        slab(1.55, 1.75, -0.20, 0.20, 0.030),
        slab(1.55, 1.70, 0.25, w, 0.020),
        slab(1.75, 1.92, -w, w, 0.015),
    )
    return Terrain("terrain2", START, GOAL, boxes,
                   "Test terrain 2: stairs up and down (1.5-3 cm) and blocks up to 3 cm.")


# Heights in millimetres, rows along y (from y = -0.4), columns along x (from x = 0.4).
_TERRAIN3_MM = (
    (0, 0, 0, 20, 25, 35, 10, 0, 0, 15, 20, 20, 25, 35, 35),
    (0, 0, 20, 30, 25, 30, 35, 0, 10, 20, 10, 0, 15, 30, 20),
    (0, 20, 30, 25, 20, 20, 20, 25, 10, 10, 15, 0, 0, 15, 20),
    (20, 25, 35, 35, 20, 0, 15, 25, 5, 15, 10, 0, 0, 25, 30),
    (0, 20, 25, 25, 5, 10, 15, 15, 10, 5, 20, 10, 15, 30, 35),
    (0, 15, 20, 0, 20, 20, 25, 25, 0, 5, 20, 20, 25, 40, 35),
    (0, 25, 15, 15, 25, 40, 30, 20, 20, 5, 15, 20, 25, 45, 35),
    (5, 15, 30, 35, 35, 35, 35, 35, 15, 5, 0, 10, 30, 35, 35),
)
_TERRAIN4_MM = (
    (20, 40, 40, 30, 30, 20, 40, 40, 40, 40, 40, 40, 30, 35, 30, 40, 35, 20, 40),
    (15, 35, 45, 60, 40, 50, 50, 50, 50, 50, 55, 40, 30, 25, 35, 30, 35, 25, 20),
    (35, 35, 25, 40, 35, 45, 45, 35, 30, 45, 55, 60, 40, 20, 50, 40, 30, 50, 20),
    (40, 35, 40, 40, 25, 35, 10, 20, 45, 35, 60, 55, 25, 40, 30, 40, 40, 35, 35),
    (40, 45, 25, 5, 45, 45, 40, 15, 15, 55, 40, 50, 40, 10, 50, 50, 50, 30, 40),
    (40, 35, 30, 35, 40, 45, 50, 50, 45, 40, 25, 35, 40, 30, 50, 45, 40, 30, 40),
    (0, 15, 35, 35, 30, 25, 35, 40, 40, 45, 30, 45, 50, 35, 35, 35, 20, 50, 35),
    (5, 45, 55, 35, 45, 35, 30, 25, 60, 45, 35, 45, 45, 35, 50, 50, 25, 10, 30),
    (35, 50, 50, 35, 40, 20, 60, 50, 55, 35, 30, 30, 40, 25, 35, 45, 35, 20, 40),
    (40, 35, 30, 40, 20, 40, 40, 40, 40, 30, 40, 35, 20, 35, 40, 30, 20, 15, 30),
)


def _terrain3() -> Terrain:
    return _grid_terrain(
        "terrain3", "Test terrain 3: a step field of 10 cm cells, heights 0-4.5 cm.",
        (0.45, -0.35), 0.10, [[v / 1000 for v in row] for row in _TERRAIN3_MM])


def _terrain4() -> Terrain:
    return _grid_terrain(
        "terrain4", "Test terrain 4: a dense step field of 8 cm cells, heights up to 6 cm.",
        (0.44, -0.36), 0.08, [[v / 1000 for v in row] for row in _TERRAIN4_MM])


# --- the rough test set (fixed data; never change them) -------------------------------------

def _stones(x0: float, x1: float, y0: float, y1: float, pitch: float, size: float,
            tops_mm) -> tuple[Box, ...]:
    """Square stepping stones on a grid over [x0, x1] x [y0, y1]; ``tops_mm[i][j]`` is the
    height of stone j of row i (rows along y)."""
    xs = np.arange(x0 + size / 2, x1 - size / 2 + 1e-9, pitch)
    ys = np.arange(y0 + size / 2, y1 - size / 2 + 1e-9, pitch)
    return tuple(slab(cx - size / 2, cx + size / 2, cy - size / 2, cy + size / 2,
                      tops_mm[i % len(tops_mm)][j % len(tops_mm[0])] / 1000)
                 for i, cy in enumerate(ys) for j, cx in enumerate(xs))


def _rough1() -> Terrain:
    w = 0.45
    boxes = (
        slab(0.45, 0.90, -w, w, 0.050),   # a mesa
        slab(1.10, 1.32, -w, w, 0.025),   # stairs up and down
        slab(1.32, 1.58, -w, w, 0.050),
        slab(1.58, 1.80, -w, w, 0.025),
    )
    return Terrain("rough1", START, GOAL, boxes,
                   "Rough test terrain 1: a 5 cm mesa, then stairs up to 5 cm and down.")


def _rough2() -> Terrain:
    w = 0.45
    boxes = (
        slab(0.45, 0.70, -w, w, 0.060),   # platforms with gaps to the ground
        slab(0.77, 1.00, -w, w, 0.060),
        slab(1.08, 1.28, -w, w, 0.055),
    ) + _stones(1.40, 1.86, -0.42, 0.42, 0.125, 0.085,
                ((60, 55, 58, 60), (57, 60, 54, 59), (60, 56, 60, 55)))
    return Terrain("rough2", START, GOAL, boxes,
                   "Rough test terrain 2: 6 cm platforms with gaps, then 6 cm stepping stones.")


# Heights in millimetres, rows along y (from y = -0.42), columns along x (from x = 1.02).
_ROUGH3_MM = (
    (10, 45, 70, 30, 55, 20),
    (35, 60, 15, 65, 40, 0),
    (0, 25, 50, 70, 10, 45),
    (55, 70, 35, 5, 60, 30),
    (20, 40, 65, 45, 25, 70),
    (60, 5, 30, 55, 70, 15),
    (40, 65, 20, 35, 0, 50),
)


def _rough3() -> Terrain:
    w = 0.45
    stairs = (
        slab(0.45, 0.66, -w, w, 0.035),
        slab(0.66, 0.92, -w, w, 0.070),
        slab(0.92, 1.02 - 0.06, -w, w, 0.035),
    )
    return _grid_terrain(
        "rough3", "Rough test terrain 3: stairs up to 7 cm, then a step field of 12 cm cells "
                  "up to 7 cm.", (1.02 + 0.06, -0.36), 0.12,
        [[v / 1000 for v in row] for row in _ROUGH3_MM], stairs)


def _rough4() -> Terrain:
    w = 0.45
    boxes = (
        slab(0.45, 0.82, -w, w, 0.080),   # a mesa
        slab(0.90, 1.10, -w, w, 0.080),   # a platform beyond a gap
        slab(1.16, 1.28, -0.30, 0.05, 0.060),  # rocks
        slab(1.20, 1.34, 0.12, 0.30, 0.075),
    ) + _stones(1.44, 1.88, -0.40, 0.40, 0.13, 0.09,
                ((80, 72, 78), (75, 80, 70), (78, 74, 80)))
    return Terrain("rough4", START, GOAL, boxes,
                   "Rough test terrain 4: an 8 cm mesa, a platform beyond a gap, rocks, and "
                   "8 cm stepping stones.")


def _flat() -> Terrain:
    return Terrain("flat", START, GOAL, (), "Flat ground, no obstacles.")


_FIXED = {"flat": _flat, "terrain1": _terrain1, "terrain2": _terrain2,
          "terrain3": _terrain3, "terrain4": _terrain4, "rough1": _rough1, "rough2": _rough2,
          "rough3": _rough3, "rough4": _rough4}


# --- training terrains ------------------------------------------------------------------------

def limit_neighbour_steps(h: np.ndarray, max_step: float) -> np.ndarray:
    """Lowers cells until every neighbour height difference, including to the ground
    around the cells (height 0), is at most ``max_step``.

    ``h`` is a grid (ny, nx) with 4-neighbours, or a profile (n,) along x.
    """
    h = np.array(h, float)
    while True:
        p = np.pad(h, 1)
        if h.ndim == 1:
            lowest = np.minimum(p[:-2], p[2:])
        else:
            lowest = np.minimum.reduce([p[:-2, 1:-1], p[2:, 1:-1], p[1:-1, :-2], p[1:-1, 2:]])
        cap = lowest + max_step
        bad = h > cap + 1e-12
        if not bad.any():
            return h
        h = np.where(bad, cap, h)


def _gen_stairs(rng: np.random.Generator) -> tuple[tuple[Box, ...], dict | None, str]:
    half_w = rng.uniform(0.35, 0.5)
    x = rng.uniform(0.36, 0.55)
    edges, heights = [x], []

    def tread(h: float) -> None:
        edges.append(min(edges[-1] + rng.uniform(0.10, 0.28), 1.95))
        heights.append(h)

    while edges[-1] < 1.6:
        # One flight: a few risers up, maybe a landing, back down.  Treads span the width,
        # so their sides are step edges to the ground too: at most 4 cm high.
        h = 0.0
        for _ in range(int(rng.integers(1, 5))):
            h = min(h + rng.uniform(0.01, 0.03), MAX_NEIGHBOUR_STEP)
            tread(h)
        if rng.random() < 0.4:
            tread(h)
        while h > 0.035:
            h = max(h - rng.uniform(0.01, 0.03), 0.0)
            tread(h)
        if h > 0 and rng.random() < 0.5:
            tread(max(h - rng.uniform(0.005, 0.03), 0.0))
        tread(0.0)  # ground between flights
    heights = limit_neighbour_steps(round_mm(heights), 0.035)
    boxes = tuple(slab(edges[i], edges[i + 1], -half_w, half_w, hz)
                  for i, hz in enumerate(heights.tolist()) if hz > 0 and edges[i + 1] > edges[i])
    return boxes, None, "flights of stairs up and down across the width"


def _gen_blocks(rng: np.random.Generator) -> tuple[tuple[Box, ...], dict | None, str]:
    boxes = []
    for _ in range(int(rng.integers(7, 15))):
        sx, sy = rng.uniform(0.08, 0.30), rng.uniform(0.08, 0.40)
        cx = rng.uniform(0.38 + sx / 2, 1.95 - sx / 2)
        cy = rng.uniform(-0.42 + sy / 2, 0.42 - sy / 2)
        h = float(round_mm(rng.uniform(0.01, 0.04)))
        boxes.append(slab(cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2, h))
        inset = rng.uniform(0.03, 0.06)
        if rng.random() < 0.5 and min(sx, sy) - 2 * inset >= 0.06:
            # A smaller block stacked on top: at most 2.5 cm above its base, 6 cm in all.
            top = float(round_mm(min(h + rng.uniform(0.01, 0.025), 0.06)))
            boxes.append(slab(cx - sx / 2 + inset, cx + sx / 2 - inset,
                               cy - sy / 2 + inset, cy + sy / 2 - inset, top))
    return tuple(boxes), None, "scattered blocks, some stacked"


def _gen_stepfield(rng: np.random.Generator) -> tuple[tuple[Box, ...], dict | None, str]:
    r = float(np.round(rng.uniform(0.06, 0.15), 3))
    x0 = rng.uniform(0.36, 0.5)
    half_w = rng.uniform(0.3, 0.5)
    nx = max(int((1.92 - x0) / r), 3)
    ny = max(int(round(2 * half_w / r)), 3)
    f = rng.normal(size=(ny, nx))
    smooth = rng.uniform(0.0, 0.7)
    p = np.pad(f, 1, mode="edge")
    avg = sum(p[1 + dy:1 + dy + ny, 1 + dx:1 + dx + nx]
              for dy in (-1, 0, 1) for dx in (-1, 0, 1)) / 9.0
    f = (1 - smooth) * f + smooth * 3.0 * avg
    f = (f - f.min()) / max(f.max() - f.min(), 1e-9)
    lo, hi = rng.uniform(-0.02, 0.01), rng.uniform(0.03, 0.065)
    h = limit_neighbour_steps(np.clip(round_mm(lo + f * (hi - lo)), 0.0, 0.06), MAX_NEIGHBOUR_STEP)
    h = round_mm(h)
    hm = {"origin": [round(x0 + r / 2, 4), round(-(ny - 1) * r / 2, 4)], "resolution": r,
          "heights": h.tolist()}
    return (), hm, f"a step field of {r * 100:.1f} cm cells"


def _gen_bars(rng: np.random.Generator) -> tuple[tuple[Box, ...], dict | None, str]:
    half_w = rng.uniform(0.35, 0.5)
    x = rng.uniform(0.36, 0.5)
    boxes = []
    while x < 1.8:
        if rng.random() < 0.6:
            length = rng.uniform(0.15, 0.40)
            x1 = min(x + length, 1.95)
            ph = float(round_mm(rng.uniform(0.015, 0.04)))
            y0, y1 = (-half_w, half_w) if rng.random() < 0.6 else sorted(
                rng.uniform(-half_w, half_w, size=2) + np.array([-0.15, 0.15]))
            y0, y1 = max(y0, -half_w), min(y1, half_w)
            boxes.append(slab(x, x1, y0, y1, ph))
            if rng.random() < 0.5 and x1 - x > 0.12 and y1 - y0 > 0.2:
                # A bar lying across the platform, inset from its edges so that it stands
                # at most 2.5 cm above the platform around it.
                bw = rng.uniform(0.02, 0.05)
                bx = rng.uniform(x + 0.03, x1 - 0.03 - bw)
                bh = float(round_mm(min(ph + rng.uniform(0.01, 0.025), 0.06)))
                boxes.append(slab(bx, bx + bw, y0 + 0.03, y1 - 0.03, bh))
            x = x1 + rng.uniform(0.04, 0.12)  # a gap (trench) down to the ground
        else:
            bw = rng.uniform(0.02, 0.05)
            boxes.append(slab(x, x + bw, -half_w, half_w, float(round_mm(rng.uniform(0.01, 0.03)))))
            x = x + bw + rng.uniform(0.08, 0.25)
    return tuple(boxes), None, "platforms with gaps between them, and bars across"


_GENERATORS = {"stairs": _gen_stairs, "blocks": _gen_blocks, "stepfield": _gen_stepfield,
               "bars": _gen_bars}


def generate_training_terrain(seed: int, kind: str) -> Terrain:
    """A random step-like training terrain of ``kind`` (one of TRAINING_KINDS).

    Deterministic for a (seed, kind); the name is ``train_<kind>_<seed>``.  Heights cover
    0-6 cm like the test terrains, neighbouring heights differ by at most 4 cm, the first
    0.36 m ahead of the start are flat; cell sizes, step depths and layouts are drawn
    differently from the test terrains.
    """
    if kind not in _GENERATORS:
        raise InputError("kind", str(kind),
                         f"unknown training terrain kind; kinds: {', '.join(TRAINING_KINDS)}")
    seed = int(seed)
    if seed < 0:
        raise InputError("seed", str(seed), "must be >= 0")
    # Each kind gets its own stream, so seed k of one kind is unrelated to seed k of another.
    rng = np.random.default_rng([0x7E55A1, TRAINING_KINDS.index(kind), seed])
    boxes, hm, what = _GENERATORS[kind](rng)
    name = f"train_{kind}_{seed}"
    description = f"Training terrain ({kind}, seed {seed}): {what}."
    if hm is not None:
        return _grid_terrain(name, description, hm["origin"], hm["resolution"], hm["heights"],
                             boxes)
    return Terrain(name, START, GOAL, boxes, description)


_TRAIN_RE = re.compile(r"^train_([a-z]+)_(\d+)$")


def training_family_name(kind: str, height: float, seed: int) -> str:
    """``train_<kind>_<height>_<seed>``, e.g. ``train_mesa_7cm_1``."""
    return f"train_{kind}_{height_label(height)}_{int(seed)}"


_TRAINING_FAMILIES = {training_family_name(*k): k for k in TRAINING_FAMILY_TERRAINS}


def training_terrain_names() -> list[str]:
    """The fixed training set (demonstrations come from these only): the step-like
    families of up to 6 cm, then the height-knob families up to 10 cm."""
    return ([f"train_{kind}_{k}" for kind in TRAINING_KINDS for k in range(_TRAINING_PER_KIND)]
            + list(_TRAINING_FAMILIES))


def generate_terrain(kind: str, height: float | None, seed: int) -> Terrain:
    """What ``footdrake terrain generate KIND [--height H] [--seed N]`` writes.

    With a height, a terrain of a height-knob family (terrain/families.py; kinds
    FAMILY_KINDS); without one, a training terrain of the step-like families
    (TRAINING_KINDS).  A kind that needs a height without one, or one with a height it has
    no knob for, is an InputError.
    """
    if height is None:
        if kind in TRAINING_KINDS:
            return generate_training_terrain(seed, kind)
        if kind in FAMILY_KINDS:
            raise InputError("--height", "missing",
                             f"kind {kind} needs an obstacle height in metres, e.g. 0.06")
        raise InputError("kind", str(kind), "unknown terrain kind; kinds: "
                         f"{', '.join(dict.fromkeys(FAMILY_KINDS + TRAINING_KINDS))}")
    if kind not in FAMILY_KINDS:
        if kind in TRAINING_KINDS:
            raise InputError("--height", str(height), f"kind {kind} has no height knob; "
                             f"kinds with one: {', '.join(FAMILY_KINDS)}")
        raise InputError("kind", str(kind), "unknown terrain kind; kinds with a height: "
                         f"{', '.join(FAMILY_KINDS)}")
    return generate_family_terrain(kind, check_family_height(height), seed)


def builtin_names() -> list[str]:
    """Every built-in terrain name: flat, terrain1..terrain4, rough1..rough4, then the
    training set."""
    return list(_FIXED) + training_terrain_names()


def builtin_kind(name: str) -> str:
    """``flat``, ``test``, ``rough`` or ``train``."""
    if name == "flat":
        return "flat"
    if name in ROUGH_NAMES:
        return "rough"
    return "test" if name in TEST_NAMES else "train"


def get_builtin(name: str) -> Terrain:
    """The built-in terrain ``name``; an unknown name is an InputError."""
    if name in _FIXED:
        return _FIXED[name]()
    if name in _TRAINING_FAMILIES:
        kind, height, seed = _TRAINING_FAMILIES[name]
        return generate_family_terrain(kind, height, seed, name=name,
                                       half_width=TRAINING_HALF_WIDTH)
    if name in training_terrain_names():
        m = _TRAIN_RE.match(name)
        return generate_training_terrain(int(m.group(2)), m.group(1))
    raise InputError("--terrain", str(name),
                     f"unknown terrain; built-in terrains: {', '.join(builtin_names())}")


def resolve_terrain(name_or_path: str, option: str = "--terrain") -> Terrain:
    """A terrain from a command-line value: an existing file or anything ending in ``.json``
    is loaded as a terrain file, anything else must be a built-in name.

    ``option`` is what an unknown name's InputError names as its source.
    """
    import os

    text = str(name_or_path)
    if os.path.isfile(text) or text.lower().endswith(".json"):
        return load_terrain(text)
    if text in _FIXED or text in training_terrain_names():
        return get_builtin(text)
    raise InputError(option, text,
                     f"unknown terrain; built-in terrains: {', '.join(builtin_names())}")


def max_neighbour_step(terrain: Terrain, resolution: float = 0.005) -> float:
    """Largest height jump between neighbouring points of a ``resolution`` grid over the
    terrain (the tallest step edge the robot meets)."""
    lo, hi = terrain.bounds_xy(margin=2 * resolution)
    # Sample at cell centres offset by half a cell so that box edges fall between samples.
    xs = np.arange(lo[0], hi[0], resolution) + resolution / 2
    ys = np.arange(lo[1], hi[1], resolution) + resolution / 2
    X, Y = np.meshgrid(xs, ys)
    h = terrain.height_at(np.stack([X, Y], axis=-1))
    dx = np.abs(np.diff(h, axis=1)).max(initial=0.0)
    dy = np.abs(np.diff(h, axis=0)).max(initial=0.0)
    return float(max(dx, dy))


def terrain_summary(terrain: Terrain, kind: str = "") -> dict:
    """Name, kind, length, highest point, tallest neighbour step and box count."""
    return {"name": terrain.name, "kind": kind, "length_m": terrain.length,
            "max_height_m": max((b.top for b in terrain.boxes), default=0.0),
            "max_step_m": max_neighbour_step(terrain), "boxes": len(terrain.boxes)}
