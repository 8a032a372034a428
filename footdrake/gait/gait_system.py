"""The crawl gait as a LeafSystem: evaluates the current StepPlan at the context time."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from footdrake.gait.crawl import CrawlConfig
from footdrake.gait.plan import StepPlan, contact_allowed, gait_targets


class CrawlGait(LeafSystem):
    """Body and foot targets of the static crawl.

    .. pydrake_system::

        name: CrawlGait
        input_ports:
        - step_plan
        output_ports:
        - body_pose_desired
        - foot_positions_desired
        - contact_allowed

    ``step_plan`` carries the FootholdPlanner's StepPlan.  ``body_pose_desired`` (x, y, z,
    roll, pitch, yaw) and ``foot_positions_desired`` (the four feet's contact points, 12)
    are gait_targets() of that plan ``preview`` seconds ahead of the context time, so that
    an IK sampling them every ``preview`` seconds can interpolate toward the next knot
    instead of extrapolating past the last one.  ``contact_allowed`` is 1.0 per foot
    where touching terrain is expected at the context time itself.
    """

    def __init__(self, crawl: CrawlConfig, preview: float = 0.0):
        super().__init__()
        self._crawl = crawl
        self._preview = preview
        self.step_plan_input = self.DeclareAbstractInputPort(
            "step_plan", AbstractValue.Make(_placeholder_plan()))
        deps = {self.time_ticket(), self.step_plan_input.ticket()}
        # Both IK-facing ports come from one gait_targets() evaluation per time.
        self._preview_cache = self.DeclareCacheEntry(
            "preview_targets",
            ValueProducer(allocate=lambda: AbstractValue.Make(
                gait_targets(_placeholder_plan(), 0.0, crawl)), calc=self.CalcPreviewTargets),
            deps)
        preview_deps = {self._preview_cache.ticket()}
        self.body_pose_output = self.DeclareVectorOutputPort(
            "body_pose_desired", BasicVector(6), self.CalcBodyPose, preview_deps)
        self.foot_positions_output = self.DeclareVectorOutputPort(
            "foot_positions_desired", BasicVector(12), self.CalcFootPositions, preview_deps)
        self.contact_allowed_output = self.DeclareVectorOutputPort(
            "contact_allowed", BasicVector(4), self.CalcContactAllowed, deps)

    def CalcPreviewTargets(self, context, value):
        plan = self.step_plan_input.Eval(context)
        value.set_value(gait_targets(plan, context.get_time() + self._preview, self._crawl))

    def CalcBodyPose(self, context, output):
        g = self._preview_cache.Eval(context)
        output.SetFromVector(np.concatenate([g.p_WB, g.rpy_WB]))

    def CalcFootPositions(self, context, output):
        output.SetFromVector(self._preview_cache.Eval(context).p_WF.reshape(12))

    def CalcContactAllowed(self, context, output):
        plan = self.step_plan_input.Eval(context)
        output.SetFromVector(contact_allowed(plan, context.get_time(), self._crawl).astype(float))


def _placeholder_plan() -> StepPlan:
    """A standing plan at the origin, the model value of the step_plan port."""
    z = np.zeros(3)
    return StepPlan(0, -1, 0.0, 1.0, np.zeros((4, 3)), z, z, z, z, z, 0.0)
