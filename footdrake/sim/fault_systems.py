"""The Drake side of SimConfig.faults (sim/faults.py): the payload and the pushes."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import LeafSystem

from footdrake.robot.model import BODY_NAME
from footdrake.sim.faults import FaultConfig, push_active

PAYLOAD_RADIUS = 0.02
"""The payload's inertia is a solid sphere's of this radius [m] (it has no geometry)."""


def add_payload(plant, model, faults: FaultConfig) -> None:
    """Welds the payload to the body (before ``Finalize``); nothing without one."""
    if faults.payload_mass <= 0:
        return
    payload = plant.AddRigidBody(
        "payload", model, SpatialInertia.SolidSphereWithMass(faults.payload_mass,
                                                             PAYLOAD_RADIUS))
    plant.WeldFrames(plant.GetBodyByName(BODY_NAME, model).body_frame(), payload.body_frame(),
                     RigidTransform(np.asarray(faults.payload_offset, float)))


class BodyPush(LeafSystem):
    """Pushes the robot's body now and then (FaultConfig's push settings).

    .. pydrake_system::

        name: BodyPush
        output_ports:
        - spatial_forces

    ``spatial_forces`` feeds the plant's applied spatial force input: the push force on the
    body's origin while a push acts, else an empty list.
    """

    def __init__(self, plant, model, faults: FaultConfig):
        super().__init__()
        self._faults = faults
        self._body_index = plant.GetBodyByName(BODY_NAME, model).index()
        self.spatial_forces_output = self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self.CalcSpatialForces)

    def CalcSpatialForces(self, context, output):
        forces = []
        if push_active(context.get_time(), self._faults):
            f = ExternallyAppliedSpatialForce()
            f.body_index = self._body_index
            f.p_BoBq_B = np.zeros(3)
            f.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(self._faults.push_force, float))
            forces.append(f)
        output.set_value(forces)


def AddBodyPush(builder, plant, model, faults: FaultConfig) -> BodyPush | None:
    """Adds and connects a BodyPush where the faults push; None (nothing added) otherwise,
    so that a walk without pushes runs no Python per plant step."""
    if not faults.pushes:
        return None
    push = builder.AddNamedSystem("body_push", BodyPush(plant, model, faults))
    builder.Connect(push.spatial_forces_output, plant.get_applied_spatial_force_input_port())
    return push
