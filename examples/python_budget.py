"""How much of the closed loop's cost the contact monitor is: the walk with and without it.

    python examples/python_budget.py [--repeats 4] [--time 20]

`footdrake bench` compares the closed-loop walk with the bare plant standing (target: 0.75
of its speed) and with the walk's joint targets replayed open loop (the physics floor).
This walks terrain1 with `proposed` for ``--time`` simulated seconds twice per repeat: as
it is, and with the ContactMonitor updating every 0.5 s instead of every 10 ms (almost no
monitor at all; its counts are then not the walk's), alternating with the bare plant, and
prints each one's median real-time factor, its ratio to the bare plant and its wall time
per simulated second.  The gap between the two walks is all that any faster monitor could
win.
"""

from __future__ import annotations

import statistics
from dataclasses import replace

from footdrake.bench import plant_only_rtf
from footdrake.cli import ArgumentParser, positive_float, positive_int, run_script
from footdrake.monitor.events import MonitorConfig
from footdrake.sim.config import SimConfig
from footdrake.sim.walk import WalkConfig, simulate_walk

SPARSE_MONITOR_PERIOD = 0.5
"""The monitor's period [s] of the walk with almost no monitor."""


def main() -> int:
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=positive_int, default=4)
    p.add_argument("--time", type=positive_float, default=20.0,
                   help="simulated seconds per walk (default 20)")
    args = p.parse_args()
    rows = {"bare plant standing": [], "walk": [],
            f"walk, monitor every {SPARSE_MONITOR_PERIOD:g} s": []}
    for _ in range(args.repeats):
        rows["bare plant standing"].append(plant_only_rtf("terrain1", args.time))
        for label, period in ((f"walk, monitor every {SPARSE_MONITOR_PERIOD:g} s",
                               SPARSE_MONITOR_PERIOD), ("walk", MonitorConfig().period)):
            sim = replace(SimConfig(), monitor=MonitorConfig(period=period))
            outcome = simulate_walk(WalkConfig(terrain="terrain1", policy="proposed", seed=0,
                                               max_sim_time=args.time, sim=sim))
            rows[label].append(outcome.record["realtime_factor"])
    bare = statistics.median(rows["bare plant standing"])
    print(f"{'':34s} {'real-time factor':>16s} {'/ bare plant':>12s} {'ms per sim s':>12s}")
    for label, values in rows.items():
        rtf = statistics.median(values)
        print(f"{label:34s} {rtf:16.2f} {rtf / bare:12.3f} {1000 / rtf:12.1f}")
    return 0


if __name__ == "__main__":
    run_script(main)
