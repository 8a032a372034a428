"""The crawl gait as a LeafSystem: evaluates the current StepPlan at the context time."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from footdrake.gait.crawl import CrawlConfig
from footdrake.gait.knots import knot_targets, placeholder_knot_targets
from footdrake.gait.plan import contact_allowed, placeholder_plan


class CrawlGait(LeafSystem):
    """Body and foot targets of the static crawl.

    .. pydrake_system::

        name: CrawlGait
        input_ports:
        - step_plan
        output_ports:
        - knot_targets
        - contact_allowed

    ``step_plan`` carries the FootholdPlanner's StepPlan.  ``knot_targets`` is that plan's
    gait.knots.KnotTargets: the body pose and the four feet's contact points at every IK
    knot of the plan (every ``knot_period`` seconds), each previewed one knot ahead, so that
    an IK sampling them can interpolate toward the next knot instead of extrapolating past
    the last one.  It depends on the plan alone, so Drake computes it once per plan.
    ``contact_allowed`` is 1.0 per foot where touching terrain is expected at the context
    time itself.
    """

    def __init__(self, crawl: CrawlConfig, knot_period: float):
        super().__init__()
        self._crawl = crawl
        self._knot_period = knot_period
        self.step_plan_input = self.DeclareAbstractInputPort(
            "step_plan", AbstractValue.Make(placeholder_plan()))
        self.knot_targets_output = self.DeclareAbstractOutputPort(
            "knot_targets", lambda: AbstractValue.Make(placeholder_knot_targets()),
            self.CalcKnotTargets, {self.step_plan_input.ticket()})
        self.contact_allowed_output = self.DeclareVectorOutputPort(
            "contact_allowed", BasicVector(4), self.CalcContactAllowed,
            {self.time_ticket(), self.step_plan_input.ticket()})

    def CalcKnotTargets(self, context, value):
        plan = self.step_plan_input.Eval(context)
        value.set_value(knot_targets(plan, self._crawl, self._knot_period, self._knot_period))

    def CalcContactAllowed(self, context, output):
        plan = self.step_plan_input.Eval(context)
        output.SetFromVector(contact_allowed(plan, context.get_time(), self._crawl).astype(float))
