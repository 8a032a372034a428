"""Faults a walk can be put through, as configuration (SimConfig.faults).

footdrake's walks vary the start pose and the perception noise by seed.  These settings
ask how a policy holds up against what else goes wrong on a real robot, none of which the
planner is told about:

- a payload of ``payload_mass`` kg fixed to the body at ``payload_offset`` (body frame, m
  from the body's centre): a rigid body welded to it, so the centre of mass moves and the
  legs carry more;
- a weak leg: the built-in PD gains of each leg's three joints scaled by
  ``leg_gain_scale`` (LF RF LH RH);
- perception off by ``perception_bias`` metres everywhere (on top of the seeded noise of
  ``perception.noise_std``);
- pushes: ``push_force`` (N, world frame) on the body's origin for ``push_duration``
  seconds, every ``push_period`` seconds from ``push_start`` on.

Foot friction is ``plant.friction`` and perception noise ``perception.noise_std``.  The
defaults are no fault at all: the diagram is then the same as without this section.
The Drake side (the payload's body, the BodyPush system) is sim/fault_systems.py.
"""

from dataclasses import dataclass, field

import numpy as np

from footdrake.errors import ConfigRangeError, check_ranges
from footdrake.robot.model import LEGS
from footdrake.terrain.heightmap import HeightMap


@dataclass
class FaultConfig:
    """Faults of a walk (module docstring); the defaults are none."""

    payload_mass: float = 0.0
    """[kg]; the body alone is 1.8 kg, the robot 2.7 kg."""
    payload_offset: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Where the payload sits, in the body frame from the body's centre [m]."""
    leg_gain_scale: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0, 1.0])
    """Factor on the PD gains (kp and kd) of each leg's joints, LF RF LH RH."""
    perception_bias: float = 0.0
    """Added to every perceived height [m]."""
    push_force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    """Force on the body during a push, world frame [N]."""
    push_duration: float = 0.2
    """[s]"""
    push_period: float = 0.0
    """Time from one push to the next [s]; 0 means no pushes."""
    push_start: float = 5.0
    """Time of the first push [s]."""

    def __post_init__(self):
        check_ranges(self, {"payload_mass": (0, 10), "perception_bias": (-0.1, 0.1),
                            "push_duration": (0, 10), "push_period": (0, 1e4),
                            "push_start": (0, 1e4)})
        for name, n, lo, hi in (("payload_offset", 3, -0.5, 0.5),
                                ("leg_gain_scale", len(LEGS), 0.0, 10.0),
                                ("push_force", 3, -100.0, 100.0)):
            v = getattr(self, name)
            if len(v) != n or not all(lo <= float(x) <= hi for x in v):
                raise ConfigRangeError(name, f"must be {n} numbers in [{lo:g}, {hi:g}], "
                                             f"got {list(v)!r}")
        if self.push_period > 0 and self.push_duration > self.push_period:
            raise ConfigRangeError("push_duration", "must not exceed push_period")

    @property
    def pushes(self) -> bool:
        return self.push_period > 0 and any(float(f) != 0.0 for f in self.push_force)


def leg_gain_scale(faults: FaultConfig, joint_name: str) -> float:
    """The gain factor of a joint (``LF_knee`` -> leg LF's factor)."""
    return float(faults.leg_gain_scale[LEGS.index(joint_name.split("_", 1)[0])])


def biased(height_map: HeightMap, faults: FaultConfig) -> HeightMap:
    """The perceived map with ``perception_bias`` added to every cell."""
    if faults.perception_bias == 0:
        return height_map
    h = np.asarray(height_map.heights, float) + faults.perception_bias
    h.setflags(write=False)
    return HeightMap(origin=height_map.origin, resolution=height_map.resolution, heights=h)


def push_active(t: float, faults: FaultConfig) -> bool:
    """Whether a push acts at time ``t``."""
    if not faults.pushes or t < faults.push_start:
        return False
    return (t - faults.push_start) % faults.push_period < faults.push_duration
