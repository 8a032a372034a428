"""The FootholdPlanner system: chooses each swing foot's target and plans the step."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import EventStatus, LeafSystem

from footdrake.gait.crawl import shift_time
from footdrake.gait.liftoff import LiftoffConfig, center_of_mass, liftoff_ready, recentred_swing
from footdrake.planning.heading import prepare_heading
from footdrake.planning.policy import FootholdPolicy
from footdrake.planning.step_planner import PlannerState, PlanningProblem, next_step
from footdrake.robot.model import BODY_NAME, FOOT_RADIUS, LEGS, SHANK_LENGTH


class FootholdPlanner(LeafSystem):
    """Foothold selection and step planning for the static crawl.

    .. pydrake_system::

        name: FootholdPlanner
        input_ports:
        - body_poses
        output_ports:
        - step_plan

    The plan lives in abstract state (a PlannerState).  A periodic unrestricted update,
    ticking once per step (``period`` = the crawl's step duration, from ``offset``), closes
    the step that has ended: it reads where the feet and the body are (from the plant's
    ``body_poses``), and next_step() builds the candidates, asks the policy and writes the
    next StepPlan, which ``step_plan`` outputs to the gait (starting from the measured body
    pose, with SimConfig.body_start's default).  Ticking only at step boundaries matters: every
    unrestricted update invalidates the whole diagram's state-dependent caches, the plant's
    contact solve included.

    With ``liftoff`` enabled (gait/liftoff.py), a second periodic unrestricted update ticks
    at each step's lift-off instant (``offset`` + the crawl's shift duration, every
    period): where the measured centre of mass (from ``body_poses`` and the bodies'
    masses) is less than ``liftoff.margin`` inside the measured stance feet's triangle, it
    postpones the swing by one period and moves the body to bring the centre of mass twice
    that far inside (gait.liftoff.recentred_swing), at most ``liftoff.max_waits`` times per
    step.
    """

    def __init__(self, plant, model, policy: FootholdPolicy, problem: PlanningProblem,
                 initial: PlannerState, period: float, offset: float = 0.0,
                 liftoff: LiftoffConfig | None = None):
        super().__init__()
        self._liftoff = liftoff or LiftoffConfig()
        self._period = period
        self._offset = offset
        self._policy = policy
        self._problem = problem
        # Per-map precomputation (a policy's terrain layers) happens here, once, and not in
        # the first decision.
        prepare = getattr(policy, "prepare", None)
        if prepare is not None:
            prepare(problem.height_map)
        prepare_heading(problem.height_map, problem.goal_xy, problem.avoid)
        self.latencies: list[float] = []
        self.landings: list = []
        """Every closed step's Landing (step_planner.landing, appended by next_step), in
        order: where each swing foot landed against its foothold (examples/
        missed_footholds.py reads them)."""
        self.decisions: list | None = None
        """Set to a list to keep every decision (decision_log.Decision: the candidates, their
        scores and the choice) in order; None keeps none (a walk saved as a recording keeps
        them, to draw them: sim/recording.draw_decisions)."""
        self._shank_index = [int(plant.GetBodyByName(f"{leg}_shank", model).index())
                             for leg in LEGS]
        self._body_index = int(plant.GetBodyByName(BODY_NAME, model).index())
        bodies = [plant.get_body(i) for i in plant.GetBodyIndices(model)]
        self._mass_bodies = [int(b.index()) for b in bodies]
        self._masses = np.array([b.default_mass() for b in bodies])
        self._p_BoBcm = [np.asarray(b.default_com(), float) for b in bodies]
        self.body_poses_input = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate())
        self._state_index = self.DeclareAbstractState(AbstractValue.Make(initial))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, offset, self.UpdatePlan)
        if self._liftoff.enabled:
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                period, offset + problem.crawl.shift_duration, self.UpdateLiftoff)
        self.step_plan_output = self.DeclareAbstractOutputPort(
            "step_plan", lambda: AbstractValue.Make(initial.plan), self.CalcStepPlan,
            {self.abstract_state_ticket(self._state_index)})

    def next_tick_after(self, t: float) -> float:
        """The first planner tick at or after ``t`` (re-placements end their standing there)."""
        k = np.ceil((t - self._offset) / self._period - 1e-9)
        return float(self._offset + max(k, 0) * self._period)

    def measured_feet(self, context) -> np.ndarray:
        """(4, 3) contact points under the foot spheres, from the plant's body poses."""
        poses = self.body_poses_input.Eval(context)
        centers = np.array([poses[i].multiply([0.0, 0.0, -SHANK_LENGTH])
                            for i in self._shank_index])
        return centers - [0.0, 0.0, FOOT_RADIUS]

    def measured_body(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(p_WB, rpy_WB) of the body, from the plant's body poses."""
        X_WB = self.body_poses_input.Eval(context)[self._body_index]
        return X_WB.translation().copy(), RollPitchYaw(X_WB.rotation()).vector()

    def measured_com(self, context) -> np.ndarray:
        """(3,) the robot's centre of mass, from the plant's body poses and the bodies'
        default masses and centres of mass."""
        poses = self.body_poses_input.Eval(context)
        p = np.array([poses[i].multiply(c) for i, c in zip(self._mass_bodies, self._p_BoBcm,
                                                             strict=True)])
        return center_of_mass(p, self._masses)

    def UpdateLiftoff(self, context, state):
        ps = context.get_abstract_state(self._state_index).get_value()
        plan = ps.plan
        lifts_at = plan.t_start + shift_time(plan.duration, self._problem.crawl)
        # DidNothing: Drake then leaves the state as it is, and the plan's dependents (the
        # gait's knot table, the IK's solutions) keep their cached values.
        if (plan.swing_leg < 0 or abs(context.get_time() - lifts_at) > 1e-6
                or ps.liftoff_waits >= self._liftoff.max_waits):
            return EventStatus.DidNothing()
        p_WCom, p_WF = self.measured_com(context), self.measured_feet(context)
        if liftoff_ready(p_WCom, p_WF, plan.swing_leg, self._liftoff.margin):
            return EventStatus.DidNothing()
        moved = recentred_swing(plan, context.get_time(), self._period, p_WCom, p_WF,
                                self._liftoff.margin)
        state.get_mutable_abstract_state(self._state_index).set_value(replace(
            ps, plan=moved, liftoff_waits=ps.liftoff_waits + 1))

    def UpdatePlan(self, context, state):
        ps = context.get_abstract_state(self._state_index).get_value()
        if context.get_time() < ps.plan.t_end - 1e-9:
            return EventStatus.DidNothing()  # the step still runs (UpdateLiftoff)
        new = next_step(ps, self.measured_feet(context), self._policy, self._problem,
                        self.latencies, self.landings, self.measured_body(context),
                        self.decisions)
        state.get_mutable_abstract_state(self._state_index).set_value(new)

    def CalcStepPlan(self, context, output):
        output.set_value(context.get_abstract_state(self._state_index).get_value().plan)

    def get_planner_state(self, context) -> PlannerState:
        return context.get_abstract_state(self._state_index).get_value()

    def set_planner_state(self, context, ps: PlannerState) -> None:
        context.get_mutable_abstract_state(self._state_index).set_value(ps)
