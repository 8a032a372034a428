"""Random terrain files, walked from the command line: refused in one line, or walked.

    python examples/fuzz_terrains.py --files 24 --seed 0 --walk-time 20 --out fuzz
    python examples/fuzz_terrains.py --files 6 --walk-time 2 --out fuzz   # what CI runs

Writes ``--files`` terrain files from a seeded generator: 0-60 boxes from 1 mm to 35 cm
tall, some stacked, random starts and goals, and in about one file in five a damaged field
(a negative size, a missing key, text for a number, a NaN, an unknown key).  Each is walked
with ``footdrake walk --terrain FILE --policy P --max-sim-time T --json OUT`` in its own
process, the policy drawn from the built-in five.  Every walk must end in one of two ways:
exit status 0 with a valid record (DESIGN.md's keys, sim/record.record_problem), or exit
status 2 with one line on stderr and no record file.  Anything else (a traceback, another
status, a record that fails its checks) is counted as a failure and printed.  The script
prints the tally and exits 1 if anything failed.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from footdrake.cli import ArgumentParser, nonneg_int, positive_float, positive_int, run_script
from footdrake.sim.record import RECORD_KEYS, record_problem

POLICIES = ("nominal", "ranking", "lee2006", "proposed", "expert")


def random_terrain_doc(rng: np.random.Generator, index: int) -> dict:
    """One random terrain document (maybe damaged on purpose)."""
    start = [float(v) for v in rng.uniform(-0.5, 0.5, 2)]
    heading = rng.uniform(-math.pi, math.pi)
    length = rng.uniform(0.5, 3.0)
    goal = [start[0] + length * math.cos(heading), start[1] + length * math.sin(heading)]
    boxes = []
    for _ in range(int(rng.integers(0, 61))):
        size = [float(rng.uniform(0.02, 0.6)), float(rng.uniform(0.02, 0.6)),
                float(np.exp(rng.uniform(np.log(0.001), np.log(0.35))))]
        c = rng.uniform(-1.0, 3.5, 2)
        base = 0.0
        if boxes and rng.random() < 0.2:  # stacked on an earlier box
            under = boxes[int(rng.integers(len(boxes)))]
            c = np.asarray(under["center"][:2])
            base = under["center"][2] + under["size"][2] / 2
        boxes.append({"center": [float(c[0]), float(c[1]), base + size[2] / 2], "size": size})
    doc = {"format": "footdrake-terrain/1", "name": f"fuzz_{index}", "start": start,
           "goal": [float(v) for v in goal], "boxes": boxes}
    if rng.random() < 0.2:
        damage = int(rng.integers(5))
        if damage == 0 and boxes:
            boxes[0]["size"][0] = -0.1
        elif damage == 1:
            del doc["goal"]
        elif damage == 2:
            doc["start"] = ["x", 0.0]
        elif damage == 3 and boxes:
            boxes[-1]["center"][2] = float("nan")
        else:
            doc["colour"] = "red"
    return doc


def walk_one(path: Path, out: Path, policy: str, walk_time: float) -> str | None:
    """Walks one file; None if it ended in one of the two allowed ways, else what happened."""
    p = subprocess.run([sys.executable, "-m", "footdrake", "walk", "--terrain", str(path),
                        "--policy", policy, "--max-sim-time", str(walk_time), "--json",
                        str(out), "--no-progress"], capture_output=True, text=True)
    if "Traceback" in p.stderr:
        return f"a traceback: {p.stderr.strip().splitlines()[-1]}"
    if p.returncode == 2:
        lines = [ln for ln in p.stderr.splitlines() if ln.startswith("footdrake: error: ")]
        if len(lines) != 1 or out.exists():
            return f"status 2 without one error line, or with a record: {p.stderr!r}"
        return None
    if p.returncode != 0:
        return f"status {p.returncode}: {p.stderr.strip()[-300:]}"
    record = json.loads(out.read_text())
    if tuple(record) != RECORD_KEYS:
        return f"record keys {list(record)}"
    problem = record_problem(record)
    return None if problem is None else f"record {problem}"


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--files", type=positive_int, default=24)
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--walk-time", type=positive_float, default=20.0,
                   help="simulated seconds per walk")
    p.add_argument("--out", required=True, help="folder for the terrain files and records")
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    tally = {"walked": 0, "refused": 0, "failed": 0}
    for i in range(args.files):
        path = out / f"fuzz_{i}.json"
        path.write_text(json.dumps(random_terrain_doc(rng, i)))
        record = out / f"fuzz_{i}.record.json"
        record.unlink(missing_ok=True)
        policy = POLICIES[int(rng.integers(len(POLICIES)))]
        problem = walk_one(path, record, policy, args.walk_time)
        if problem is not None:
            tally["failed"] += 1
            print(f"{path} ({policy}): {problem}")
        else:
            tally["walked" if record.exists() else "refused"] += 1
    print(f"{args.files} files: {tally['walked']} walked, {tally['refused']} refused in one "
          f"line, {tally['failed']} failed")
    return 1 if tally["failed"] else 0


if __name__ == "__main__":
    run_script(main)
