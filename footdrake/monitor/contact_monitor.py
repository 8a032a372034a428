"""The ContactMonitor system: collision events and fall-overs from the plant's contacts."""

from __future__ import annotations

import math
from dataclasses import replace

from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem

from footdrake.monitor.events import (
    CHANNELS,
    MonitorConfig,
    MonitorState,
    roll_pitch_from_quaternion,
    update_monitor_vector,
)
from footdrake.robot.model import BODY_NAME, LEGS


def robot_geometry_channels(plant, scene_graph, model) -> dict:
    """Maps each robot collision GeometryId to its channel index in CHANNELS."""
    inspector = scene_graph.model_inspector()
    channel = {}
    for gid in plant.GetCollisionGeometriesForBody(plant.GetBodyByName(BODY_NAME, model)):
        channel[gid] = CHANNELS.index("body")
    for leg in LEGS:
        for part in ("thigh", "shank"):
            body = plant.GetBodyByName(f"{leg}_{part}", model)
            for gid in plant.GetCollisionGeometriesForBody(body):
                name = inspector.GetName(gid)
                kind = "foot" if "foot" in name else part
                channel[gid] = CHANNELS.index(f"{leg}_{kind}")
    return channel


class ContactMonitor(LeafSystem):
    """Counts collision events and detects fall-overs (DESIGN.md section 5).

    .. pydrake_system::

        name: ContactMonitor
        input_ports:
        - contact_results
        - plant_state
        - contact_allowed
        output_ports:
        - metrics

    ``contact_results`` and ``plant_state`` come from the MultibodyPlant, ``contact_allowed``
    from the gait.  A periodic discrete update feeds per-channel contact forces with
    terrain to update_monitor(); ``metrics`` is (collisions, falls, fallen) where fallen is
    1.0 from a fall until the simulation loop re-places the robot (reset_after_fall).

    The MonitorState is kept as a discrete-state vector, not abstract state: a discrete
    update at a plant step shares the plant's contact solve, whereas an unrestricted
    update invalidates every state-dependent cache in the diagram and makes the plant
    solve contact twice (measured: half the real-time factor at 250 Hz).
    """

    def __init__(self, plant, scene_graph, model, terrain_geometry_ids,
                 config: MonitorConfig | None = None):
        super().__init__()
        self._cfg = config or MonitorConfig()
        self._max_tilt = math.radians(self._cfg.max_tilt_deg)
        # Keyed by the ids' integer values: hashing a GeometryId object costs more.
        self._channel = {gid.get_value(): ch for gid, ch in
                         robot_geometry_channels(plant, scene_graph, model).items()}
        self._terrain = {gid.get_value() for gid in terrain_geometry_ids}
        self.contact_results_input = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        # The body's attitude comes from its floating-base quaternion in the plant's state
        # vector: cheaper than the list of every body's pose.
        self._quaternion_start = plant.GetBodyByName(BODY_NAME, model).floating_positions_start()
        self.plant_state_input = self.DeclareVectorInputPort(
            "plant_state", plant.num_positions() + plant.num_velocities())
        self.contact_allowed_input = self.DeclareVectorInputPort("contact_allowed", 4)
        self._state_index = self.DeclareDiscreteState(MonitorState.initial().to_vector())
        self.DeclarePeriodicDiscreteUpdateEvent(self._cfg.period, 0.0, self.UpdateMonitor)
        self.metrics_output = self.DeclareVectorOutputPort(
            "metrics", BasicVector(3), self.CalcMetrics,
            {self.discrete_state_ticket(self._state_index)})

    def channel_forces(self, contact_results) -> list:
        """Total terrain contact force per channel, a list of 13 floats.  Plain Python
        floats throughout: arithmetic on numpy scalars, and an array at the end, took
        twice the time of the pybind reads themselves."""
        forces = [0.0] * len(CHANNELS)
        channel, terrain = self._channel, self._terrain
        for i in range(contact_results.num_point_pair_contacts()):
            info = contact_results.point_pair_contact_info(i)
            pair = info.point_pair()
            a, b = pair.id_A.get_value(), pair.id_B.get_value()
            if a in terrain:
                ch = channel.get(b)
            elif b in terrain:
                ch = channel.get(a)
            else:
                continue
            if ch is not None:
                fx, fy, fz = info.contact_force().tolist()
                forces[ch] += math.sqrt(fx * fx + fy * fy + fz * fz)
        return forces

    def UpdateMonitor(self, context, discrete_state):
        forces = self.channel_forces(self.contact_results_input.Eval(context))
        i = self._quaternion_start
        roll, pitch = roll_pitch_from_quaternion(
            *self.plant_state_input.Eval(context)[i:i + 4].tolist())
        tilted = max(abs(roll), abs(pitch)) > self._max_tilt
        x = update_monitor_vector(context.get_discrete_state(self._state_index).get_value(),
                                  context.get_time(), forces,
                                  lambda: self.contact_allowed_input.Eval(context) > 0.5,
                                  tilted, self._cfg)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(x)

    def CalcMetrics(self, context, output):
        s = self.get_monitor_state(context)
        output.SetFromVector([s.collisions, s.falls, float(s.fallen)])

    def get_monitor_state(self, context) -> MonitorState:
        return MonitorState.from_vector(context.get_discrete_state(self._state_index).get_value())

    def reset_after_fall(self, context, count_fall: bool = False) -> None:
        """Clears the fallen flag and contact history after the robot was re-placed;
        ``count_fall`` adds a fall the monitor did not see itself (a stuck robot)."""
        s = self.get_monitor_state(context).recovered()
        if count_fall:
            s = replace(s, falls=s.falls + 1)
        context.get_mutable_discrete_state(self._state_index).SetFromVector(s.to_vector())
