"""Walk one of the paper's test terrains in Drake and save the Meshcat recording.

    python examples/walk_terrain.py [--terrain terrain2] [--policy proposed] [--seed 0]
                                    [--max-sim-time S] [--html walk_terrain.html]

The quadruped (models/quadruped.urdf) crawls across the terrain in MultibodyPlant with
SAP contact; the FootholdPlanner chooses every swing foot's target with the chosen policy
(the paper's method, ``proposed``, by default), Drake InverseKinematics turns body and foot
targets into joint targets, and the joints' PD actuators track them.  The recording is a
self-contained HTML file: open it in any browser, offline.
"""

import json
import sys

from footdrake.cli import ArgumentParser, nonneg_int, positive_float, run_script
from footdrake.sim.walk import WalkConfig, run_walk


def main():
    p = ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--terrain", default="terrain1")
    p.add_argument("--policy", default="proposed")
    p.add_argument("--seed", type=nonneg_int, default=0)
    p.add_argument("--max-sim-time", type=positive_float, default=None)
    p.add_argument("--html", default="walk_terrain.html")
    args = p.parse_args()
    # A progress bar for a person watching, as `footdrake walk` shows; none in logs and pipes.
    record = run_walk(WalkConfig(terrain=args.terrain, policy=args.policy, seed=args.seed,
                                 max_sim_time=args.max_sim_time, html=args.html,
                                 progress=sys.stderr.isatty()))
    print(json.dumps(record, indent=2))
    print(f"recording saved to {args.html}")


if __name__ == "__main__":
    run_script(main)
