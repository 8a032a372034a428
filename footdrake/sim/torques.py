"""Joint torques of a walk against the actuators' effort limit.

The URDF gives every actuator an effort limit of 4 N m, and Drake clamps the PD
actuators' output to it: a joint that asks for more works *at* the limit.  How close a
walk comes to it, and for how long it sits there, says whether a harder terrain is out of
the robot's strength or out of its planning.  ``TorqueMeter`` samples the plant's net
actuation through a Simulator monitor (attach it with ``simulate_walk``'s ``on_start``:
it only reads), and ``summarize_torques`` reduces the samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import EventStatus

from footdrake.robot.model import JOINT_NAMES

AT_LIMIT_FRACTION = 0.999
"""A sample with |tau| at or above this fraction of the effort limit counts as at the limit
(the clamp returns the limit itself, up to rounding)."""


@dataclass(frozen=True, eq=False)
class TorqueSummary:
    """Peak joint torques of one walk and the share of its samples at the effort limit.

    Attributes:
      peak_nm: (12,) the largest |tau| of each joint, JOINT_NAMES order [N m].
      at_limit_share: (12,) the share of samples with each joint at the limit.
      any_at_limit_share: the share of samples with some joint at the limit.
      limit_nm: the effort limit [N m].
      samples: how many samples the summary is of.
    """

    peak_nm: np.ndarray
    at_limit_share: np.ndarray
    any_at_limit_share: float
    limit_nm: float
    samples: int

    @property
    def peak_joint(self) -> str:
        """The joint with the largest peak (the first of equals)."""
        return JOINT_NAMES[int(np.argmax(self.peak_nm))]

    @property
    def most_at_limit_joint(self) -> str:
        """The joint most often at the limit, or "" when none ever is."""
        if not self.at_limit_share.any():
            return ""
        return JOINT_NAMES[int(np.argmax(self.at_limit_share))]


def summarize_torques(tau: np.ndarray, limit_nm: float) -> TorqueSummary:
    """The TorqueSummary of samples ``tau`` (n, 12) of the joints' net actuation [N m]."""
    tau = np.abs(np.asarray(tau, float).reshape(-1, len(JOINT_NAMES)))
    if not len(tau):
        zeros = np.zeros(len(JOINT_NAMES))
        return TorqueSummary(zeros, zeros, 0.0, float(limit_nm), 0)
    at = tau >= AT_LIMIT_FRACTION * limit_nm
    return TorqueSummary(tau.max(0), at.mean(0), float(at.any(1).mean()), float(limit_nm),
                         len(tau))


def effort_limit(plant, model) -> float:
    """The smallest effort limit of ``model``'s actuators [N m] (the URDF's 4 N m)."""
    return float(min(plant.get_joint_actuator(i).effort_limit()
                     for i in plant.GetJointActuatorIndices(model)))


class TorqueMeter:
    """Samples a walk's joint torques every ``period`` seconds through a Simulator monitor.

    Pass ``meter.attach`` as simulate_walk's ``on_start``; after the walk, ``summary()``.
    The monitor replaces any other monitor of the simulator.  Each sample also keeps the
    ContactMonitor's fall count, so that a summary can stop at the first fall: a fall and
    the re-placement after it drive every joint to the limit, whatever the walk did before.
    """

    def __init__(self, period: float = 0.01):
        if not period > 0:
            raise ValueError(f"period must be > 0, got {period!r}")
        self.period = float(period)
        self._samples: list[np.ndarray] = []
        self._falls: list[int] = []
        self._next = 0.0
        self.limit_nm = float("nan")

    def attach(self, walk, simulator) -> None:
        plant, model = walk.plant, walk.model
        self.limit_nm = effort_limit(plant, model)
        port = plant.get_net_actuation_output_port(model)
        contact_monitor = walk.monitor

        def monitor(root_context):
            t = root_context.get_time()
            if t + 1e-9 >= self._next:
                self._next = t + self.period
                tau = port.Eval(plant.GetMyContextFromRoot(root_context))
                self._samples.append(np.array(tau, float))
                state = contact_monitor.get_monitor_state(
                    contact_monitor.GetMyContextFromRoot(root_context))
                self._falls.append(int(state.falls))
            return EventStatus.Succeeded()

        simulator.set_monitor(monitor)

    def summary(self, before_first_fall: bool = False) -> TorqueSummary:
        """The summary of every sample, or of those before the first fall was counted."""
        tau = np.array(self._samples) if self._samples else np.zeros((0, len(JOINT_NAMES)))
        if before_first_fall:
            tau = tau[np.asarray(self._falls, int) == 0] if self._falls else tau
        return summarize_torques(tau, self.limit_nm)
