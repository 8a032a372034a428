"""Variants of the bundled robot file, made from its text (for $FOOTDRAKE_URDF).

The one here turns the hind knees back.  The bundled robot's knees point toward the body
centre, as LittleDog's do: the front knees back, the hind knees forward.  A hind knee
pointing forward meets the riser of a step that its leg climbs
(docs/limitations.md#the-second-hind-leg-onto-a-step).  Turning the hind legs' hip-pitch
and knee axes from +y to -y mirrors their joint coordinates, so Table 1's hind limits,
unchanged, give them the front legs' ranges about +y, and the closed-form leg
(robot/model.py, which reads the axes from the file) bends every knee back.
"""

from __future__ import annotations

import re

from footdrake.robot.model import LEGS

HIND_LEGS = tuple(leg for leg in LEGS if leg.endswith("H"))


def hind_knees_back(urdf_text: str) -> str:
    """The robot file ``urdf_text`` with its hind legs' hip-pitch and knee axes turned from
    0 1 0 to 0 -1 0 (ValueError where one of those joints has no such axis)."""
    out = urdf_text
    for leg in HIND_LEGS:
        for joint in ("hip_pitch", "knee"):
            pattern = re.compile(
                rf'(<joint name="{leg}_{joint}"[^>]*>(?:(?!</joint>).)*?<axis xyz=")0 1 0(")',
                re.DOTALL)
            out, n = pattern.subn(r"\g<1>0 -1 0\g<2>", out)
            if n != 1:
                raise ValueError(f"{leg}_{joint}: no joint with axis 0 1 0 to turn")
    return out
