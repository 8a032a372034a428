"""Write the robot with its hind knees pointing back, for $FOOTDRAKE_URDF.

    python examples/knees_back_robot.py --out knees_back.urdf
    FOOTDRAKE_URDF=knees_back.urdf footdrake ladder --heights 0.06 --out L

The bundled robot's hind knees point forward, toward the body centre, as LittleDog's do.
This writes models/quadruped.urdf with the hind legs' hip-pitch and knee axes turned to
-y (footdrake/robot/variants.py): Table 1's limits, the masses and the geometry stay as
they are, and every knee bends back.  Every footdrake command then walks that robot where
$FOOTDRAKE_URDF names the file; the bundled model was learned on the bundled robot, so
learn one for this robot first (docs/robot-and-diagram.md#another-robot-file).
"""

from __future__ import annotations

from footdrake.cli import ArgumentParser, run_script
from footdrake.io import atomic_write_text, check_output_file
from footdrake.robot.model import bundled_urdf_path
from footdrake.robot.variants import hind_knees_back


def main() -> int:
    parser = ArgumentParser(prog="knees_back_robot.py", description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True, help="the robot file to write")
    args = parser.parse_args()
    check_output_file("--out", args.out)
    atomic_write_text(args.out, hind_knees_back(bundled_urdf_path().read_text()))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    run_script(main)
