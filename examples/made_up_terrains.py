"""Terrain files beyond the test set, for a robustness check of the policies.

    python examples/made_up_terrains.py --out sweep_terrains [--seed 7] [--max-height 0.06]
    footdrake evaluate --terrains sweep_terrains/*.json \\
        --policies proposed lee2006 ranking nominal expert --runs 1 --jobs 2 --out sweep

Writes 14 ``footdrake-terrain/1`` files (docs/terrains.md; how the policies walk them:
docs/limitations.md), all from one seeded generator, so the same files come out every
time:

- ``rand0`` ... ``rand5``: 5 to 25 boxes each, 3-40 cm wide, 0.5-6 cm high (``--max-height``
  sets the 6 cm; the boxes' places and sizes do not depend on it), scattered over the 2 m
  to the goal;
- ``grid``: 30 random 1-5 cm blocks given as a height-map grid (1 cm cells), which the
  terrain reader turns into boxes;
- ``diag``: a 4 cm box crossed toward a goal 22 degrees off the start heading;
- ``step4cm``: one 4 cm step, 20 cm long, straight across the path;
- ``long``: a 4.2 m course of 12 slabs 2-6 cm high;
- ``wall``: a 20 cm wall across the path, too high to step over;
- ``behind``, ``flatdiag``, ``flatside``: flat ground with the goal behind the start, on
  a diagonal and to the side (the robot starts facing +x).

None of them is a test terrain or was used to tune anything.
"""

from pathlib import Path

import numpy as np

from footdrake.cli import ArgumentParser, nonneg_int, run_script
from footdrake.errors import InputError
from footdrake.io import atomic_write_json
from footdrake.terrain.io import load_terrain


def made_up_terrains(seed: int = 7, max_height: float = 0.06) -> dict[str, dict]:
    """The terrain documents by name (JSON-ready dicts, ``footdrake-terrain/1``);
    ``max_height`` is the highest box of the random fields [m]."""
    rng = np.random.default_rng(seed)
    docs = {}

    def add(name, start, goal, boxes, **extra):
        docs[name] = {"format": "footdrake-terrain/1", "name": name, "start": start,
                      "goal": goal, "boxes": boxes, **extra}

    def box(x, y, z_top, sx, sy):
        return {"center": [float(x), float(y), float(z_top) / 2],
                "size": [float(sx), float(sy), float(z_top)]}

    for i in range(6):
        boxes = []
        for _ in range(rng.integers(5, 25)):
            x, y = rng.uniform(0.35, 1.9), rng.uniform(-0.4, 0.4)
            sx, sy = rng.uniform(0.03, 0.4, 2)
            boxes.append(box(x, y, rng.uniform(0.005, max_height), sx, sy))
        add(f"rand{i}", [0.0, 0.0], [2.1, 0.0], boxes)
    add("diag", [0.0, 0.0], [1.5, 0.6], [box(0.7, 0.3, 0.04, 0.2, 0.8)])
    add("wall", [0.0, 0.0], [1.2, 0.0], [box(0.6, 0.0, 0.2, 0.1, 2.0)])
    heights = np.zeros((60, 200))
    for _ in range(30):
        r, c = rng.integers(0, 60), rng.integers(30, 200)
        heights[max(r - 5, 0):r + 5, c:c + 8] = rng.uniform(0.01, 0.05)
    add("grid", [0.0, 0.0], [1.9, 0.0], [],
        heightmap={"origin": [0.0, -0.3], "resolution": 0.01,
                   "heights": heights.round(4).tolist()})
    add("long", [0.0, 0.0], [4.2, 0.0],
        [box(0.5 + 0.3 * k, 0.0, 0.02 * (k % 3 + 1), 0.15, 1.0) for k in range(12)])
    add("behind", [0.0, 0.0], [-1.0, 0.0], [])
    add("flatdiag", [0.0, 0.0], [1.5, 0.6], [])
    add("flatside", [0.0, 0.0], [0.0, 1.5], [])
    add("step4cm", [0.0, 0.0], [2.0, 0.0], [box(1.0, 0.0, 0.04, 0.2, 2.0)])
    return docs


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", required=True, help="folder for the terrain files (made if missing)")
    p.add_argument("--seed", type=nonneg_int, default=7)
    p.add_argument("--max-height", type=float, default=0.06,
                   help="highest box of the random fields rand0-rand5 [m] (default 0.06; "
                        "the built-in terrains keep neighbouring heights within 0.04)")
    args = p.parse_args()
    if not 0.005 < args.max_height <= 0.3:
        raise InputError("--max-height", args.max_height, "must be in (0.005, 0.3] m")
    out = Path(args.out)
    docs = made_up_terrains(args.seed, args.max_height)
    try:
        out.mkdir(parents=True, exist_ok=True)
        for name, doc in docs.items():
            path = out / f"{name}.json"
            atomic_write_json(path, doc)
            load_terrain(path)  # each file must read back as a terrain
    except OSError as e:  # run_script reports it in one line, with status 2
        raise InputError(args.out, "folder", e.strerror or str(e)) from None
    print(f"wrote {len(docs)} terrain files to {out}")


if __name__ == "__main__":
    run_script(main)
