"""How high each leg lifts its foot, by where the foot stands relative to its hip.

    python examples/lift_reach.py [--body-height 0.105] [--legs RF RH]

For a level body ``--body-height`` above the ground, prints, for each leg, the highest
contact point (world z, in cm) the closed-form leg reaches (Table 1's limits with no
margin: robot.kinematics.foot_reachable) with the foot ``dx`` before (+) or behind (-) its
hip and ``dy`` out of (+) or in from (-) the hip's line.  A swing must pass over what its
travel crosses from such positions (gait/swing.swing_reach_clear): the foot lifts highest
6-9 cm before or behind the hip, least under it (the closed-form leg keeps a foot at
least 4 cm from its hip: robot.kinematics.reach_ok), and less the
farther it stands out of the hip's line (the hip roll limit).
"""

import numpy as np

from footdrake.cli import ArgumentParser, positive_float, run_script
from footdrake.robot.kinematics import foot_reachable
from footdrake.robot.model import LEGS, p_BH

DX = (-0.08, -0.05, -0.02, 0.0, 0.03, 0.06, 0.09)
DY = (-0.02, -0.01, 0.0, 0.01, 0.02, 0.03)
HEIGHTS = np.arange(0.0, 0.15, 0.0025)


def max_lift(leg: int, body_height: float, dx: float, dy: float) -> float:
    """The highest reachable contact point [m] above (dx, dy) from the hip (nan if none)."""
    hip = p_BH[leg]
    side = 1.0 if hip[1] > 0 else -1.0
    pts = np.array([[hip[0] + dx, hip[1] + side * dy, z] for z in HEIGHTS])
    ok = foot_reachable(pts, leg, np.array([0.0, 0.0, body_height]), np.zeros(3), 0.0, 0.0)
    return float(HEIGHTS[ok].max()) if ok.any() else float("nan")


def main():
    p = ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--body-height", type=positive_float, default=0.105)
    p.add_argument("--legs", nargs="+", default=["RF", "RH"], choices=LEGS)
    args = p.parse_args()
    header = " ".join(f"{100 * dx:+5.0f}" for dx in DX)
    for name in args.legs:
        leg = LEGS.index(name)
        print(f"{name}, body {100 * args.body_height:.1f} cm up: the highest foot [cm]")
        print(f"  dx [cm]  {header}")
        for dy in DY:
            row = " ".join(f"{100 * max_lift(leg, args.body_height, dx, dy):5.1f}" for dx in DX)
            print(f"  dy {100 * dy:+.0f} cm {row}")


if __name__ == "__main__":
    run_script(main)
