"""Joint targets from body and foot targets, by Drake InverseKinematics."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import NloptSolver, SnoptSolver, SolverOptions
from pydrake.systems.framework import LeafSystem, ValueProducer
from pydrake.systems.primitives import DiscreteTimeIntegrator, Multiplexer

from footdrake.gait.knots import placeholder_knot_targets
from footdrake.robot.kinematics import feet_in_body, nearest_leg_angles
from footdrake.robot.model import (
    BODY_NAME,
    FOOT_FRAMES,
    JOINT_NAMES,
    legs_inverse_kinematics,
    urdf_path,
)


class FootIKSolver:
    """Whole-robot InverseKinematics with the body as the reference frame.

    The floating base is pinned at the desired body pose by expressing the foot targets in
    the body frame of a fixed-base copy of the model (12 joint variables instead of 19).
    Each foot frame has a PositionConstraint (a box of half-width ``tolerance`` around its
    target), joint limits are Table 1's, and a small quadratic cost keeps the solution near
    a reference: by default the closed-form leg IK's solution, which is also the initial
    guess.  Where that guess is feasible it is the optimum and the solver stops at once;
    where it is not (a joint limit, an out-of-reach foot) the solver finds the nearest
    feasible angles or reports failure.  (A reference elsewhere, such as the previous
    knot's angles, moves the optimum by less than the 0.1 mm box but makes every solve
    iterate: measured 130 against 640 us per solve in the walking loop.)  The program is
    built once; each solve only updates bounds, cost and guess.

    ``solver``: "nlopt" (Drake's NloptSolver, SLSQP, at most ``max_evaluations`` function
    evaluations) or "snopt".  From the closed-form guess both return the same joint
    angles (identical on 200 random targets, the same 180 solved), but NLopt's fixed cost
    per solve is about a third of SNOPT's (footdrake bench: 0.09 against 0.29 ms median),
    and the IK runs once per 40 ms knot: the default.  The evaluation cap bounds the time
    NLopt spends on an unreachable target (up to 24 ms uncapped) before reporting failure.
    """

    SOLVERS = ("nlopt", "snopt")

    def __init__(self, tolerance: float = 1e-4, regularization: float = 1e-3,
                 solver: str = "nlopt", max_evaluations: int = 20):
        if solver not in self.SOLVERS:
            raise ValueError(f"IK solver must be one of {self.SOLVERS}, got {solver!r}")
        plant = MultibodyPlant(0.0)
        Parser(plant).AddModels(str(urdf_path()))
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(BODY_NAME), RigidTransform())
        plant.Finalize()
        self._plant = plant
        self._tol = tolerance
        self._ik = InverseKinematics(plant, plant.CreateDefaultContext(), with_joint_limits=True)
        self._q = self._ik.q()
        # Map the fixed-base plant's position order onto JOINT_NAMES order.
        self._order = np.array([plant.GetJointByName(n).position_start() for n in JOINT_NAMES])
        self._constraints = [
            self._ik.AddPositionConstraint(plant.GetFrameByName(f), np.zeros(3),
                                           plant.world_frame(), np.zeros(3), np.zeros(3))
            for f in FOOT_FRAMES
        ]
        # The joint limits' bounding box and the four feet's boxes: what a guess must meet.
        self._all_constraints = self._ik.prog().GetAllConstraints()
        self._reg = regularization
        self._Q = 2 * regularization * np.eye(12)
        self._cost = self._ik.get_mutable_prog().AddQuadraticErrorCost(
            regularization * np.eye(12), np.zeros(12), self._q)
        self._solver = NloptSolver() if solver == "nlopt" else SnoptSolver()
        self._options = SolverOptions()
        if solver == "nlopt":
            self._options.SetOption(NloptSolver.id(), NloptSolver.MaxEvalName(),
                                    int(max_evaluations))
        self.solve_times: list[float] = []
        """Wall time of every solve() [s]: the check of the guess, and the solver where
        it runs."""
        self.feasible_guesses = 0
        """Solves answered by the closed-form guess, with no solver call (solve())."""

    def solve(self, p_WB: np.ndarray, rpy_WB: np.ndarray, p_WF: np.ndarray,
              always_solve: bool = False) -> tuple[np.ndarray, bool]:
        """Joint angles (12, JOINT_NAMES order) putting the feet' contact points on
        ``p_WF`` (4, 3) with the body at (p_WB, rpy_WB); and whether IK succeeded.

        Where the closed-form guess satisfies every constraint of the program (Drake's
        CheckSatisfied, with no tolerance), it is returned without calling the solver:
        the cost is zero there, so the guess is the program's global optimum, and the
        solver returns it unchanged (checked on 1,254 walking knots of terrain1, terrain4
        and rough2: identical to the last bit).  That is most knots of a walk, and the
        check costs a tenth of a solve.  ``always_solve`` calls the solver anyway (the
        bench times it)."""
        t0 = time.perf_counter()
        p_BF = feet_in_body(p_WF, p_WB, rpy_WB)
        for c, target in zip(self._constraints, p_BF, strict=True):
            c.evaluator().set_bounds(target - self._tol, target + self._tol)
        q_guess, _ = legs_inverse_kinematics(p_BF)
        # The guess is also the cost's reference (see the class docstring).
        x_guess = np.empty(12)
        x_guess[self._order] = q_guess.reshape(12)
        if not always_solve and self._ik.prog().CheckSatisfied(self._all_constraints, x_guess,
                                                               0.0):
            self.feasible_guesses += 1
            self.solve_times.append(time.perf_counter() - t0)
            return q_guess.reshape(12), True
        # Quadratic error cost: reg * |x - x_guess|^2 = x'Qx/2 + b'x + c with Q = 2 reg I.
        self._cost.evaluator().UpdateCoefficients(
            self._Q, -2 * self._reg * x_guess, self._reg * x_guess @ x_guess)
        result = self._solver.Solve(self._ik.prog(), x_guess, self._options)
        self.solve_times.append(time.perf_counter() - t0)
        x = result.GetSolution(self._q)
        return x[self._order], bool(result.is_success())


@dataclass(frozen=True, eq=False)
class KnotSolutions:
    """FootIK's IK of one KnotTargets table: ``q[i]`` (12, JOINT_NAMES order) and whether
    it succeeded, ``ok[i]``, for the table's knot i."""

    q: np.ndarray
    ok: np.ndarray

    def __deepcopy__(self, memo):
        return self  # immutable: pydrake copies cached abstract values on every set


class FootIK(LeafSystem):
    """Turns gait targets into joint velocity commands that reach the IK solution.

    .. pydrake_system::

        name: FootIK
        input_ports:
        - knot_targets
        - joint_positions_commanded
        output_ports:
        - joint_velocities_desired

    ``knot_targets`` is the gait's gait.knots.KnotTargets: for every knot of the current
    plan (one every ``period`` seconds) the body pose and the four feet's contact points
    (LF RF LH RH) of the *next* knot.  A periodic discrete update at each knot outputs the
    constant joint velocity that carries ``joint_positions_commanded`` to the IK solution
    (FootIKSolver) of its targets by the next knot.

    The IK of a plan's knots is solved in one batch, the first time a knot of the plan
    needs it: the cache entry ``knot_solutions`` depends on ``knot_targets`` alone, so Drake
    recomputes it once per plan, and each knot's update only looks its angles up.  Solved
    back to back, the knots run warm (a knot's IK solved alone between plant steps runs
    several times slower); the angles are the same, since each solve depends on its own
    targets only.  A knot time the table does not hold is solved on the spot.

    AddFootIK closes that loop with Drake's (C++) DiscreteTimeIntegrator at the plant step:
    the commanded joint positions then move linearly between knots (a first-order hold) and
    Python runs once per knot, not once per plant step.

    When IK fails (a foot target out of its leg's reach or past a joint limit) the failure
    is counted and, with ``fallback="nearest"`` (the default), every leg goes to
    robot.kinematics.nearest_leg_angles of its target: the legs that reach theirs follow
    them, and a foot that cannot reach its target gets as near as its leg goes.  With
    ``"hold"`` (the walks reported before 2026-12-17's fourth run) the whole command holds
    still instead: one swing foot's apex out of reach then froze all twelve joints,
    the swing foot in mid-air short of its foothold, and on the training terrains it was
    the main cause of missed footholds (CHANGELOG.md).
    """

    FALLBACKS = ("nearest", "hold")

    def __init__(self, period: float = 0.02, plant_time_step: float = 0.002,
                 tolerance: float = 1e-4, solver: str = "nlopt", fallback: str = "nearest"):
        super().__init__()
        if fallback not in self.FALLBACKS:
            raise ValueError(f"IK fallback must be one of {self.FALLBACKS}, got {fallback!r}")
        self._period = period
        self._h = plant_time_step
        self._fallback = fallback
        self.solver = FootIKSolver(tolerance, solver=solver)
        self.failures = 0
        self.knot_targets_input = self.DeclareAbstractInputPort(
            "knot_targets", AbstractValue.Make(placeholder_knot_targets()))
        self.joint_positions_input = self.DeclareVectorInputPort("joint_positions_commanded", 12)
        self._solutions = self.DeclareCacheEntry(
            "knot_solutions",
            ValueProducer(allocate=lambda: AbstractValue.Make(KnotSolutions(np.zeros((0, 12)),
                                                                            np.zeros(0, bool))),
                          calc=self.CalcKnotSolutions),
            {self.knot_targets_input.ticket()})
        self._state_index = self.DeclareDiscreteState(np.zeros(12))  # the velocity command
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self.UpdateIK)
        self.joint_velocities_output = self.DeclareStateOutputPort(
            "joint_velocities_desired", self._state_index)

    def CalcKnotSolutions(self, context, value):
        solved = [self.solver.solve(g.p_WB, g.rpy_WB, g.p_WF)
                  for g in self.knot_targets_input.Eval(context).targets]
        value.set_value(KnotSolutions(np.array([q for q, _ in solved]).reshape(-1, 12),
                                      np.array([ok for _, ok in solved], bool)))

    def UpdateIK(self, context, discrete_state):
        t = context.get_time()
        knots = self.knot_targets_input.Eval(context)
        i = knots.index(t)
        if i is not None:
            g = knots.targets[i]
            solutions = self._solutions.Eval(context)
            q_next, ok = solutions.q[i], bool(solutions.ok[i])
        else:
            g = knots.at(t)
            q_next, ok = self.solver.solve(g.p_WB, g.rpy_WB, g.p_WF)
        v_old = context.get_discrete_state(self._state_index).get_value()
        q_now = self.joint_positions_input.Eval(context)
        if not ok:
            self.failures += 1
            if self._fallback == "nearest":
                q_next = nearest_leg_angles(feet_in_body(g.p_WF, g.p_WB, g.rpy_WB)).reshape(12)
            else:
                q_next = q_now + self._h * v_old  # where this step's integration leaves it
        # The integrator's update at this instant still uses v_old (all discrete updates
        # read the pre-update context), so v covers the remaining period - h.
        v = (q_next - q_now - self._h * v_old) / (self._period - self._h)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(v)

    def reset(self, context) -> None:
        """Stops the velocity command (after the robot was re-placed)."""
        context.get_mutable_discrete_state(self._state_index).SetFromVector(np.zeros(12))


def AddFootIK(builder, period: float, plant_time_step: float, solver: str = "nlopt",
              fallback: str = "nearest"):
    """Adds FootIK (``fallback``: what it commands where IK fails) and the C++ hold that
    turns its velocities into the PD's desired state.

    Returns (ik, integrator, desired_state_port): ``desired_state_port`` outputs
    [q_d; v_d] in JOINT_NAMES order for ``plant.get_desired_state_input_port(model)``.
    The held positions start at zero: set them with set_joint_command before simulating.
    """
    ik = builder.AddNamedSystem("foot_ik", FootIK(period, plant_time_step, solver=solver,
                                                  fallback=fallback))
    integrator = builder.AddNamedSystem("joint_command_hold",
                                        DiscreteTimeIntegrator(12, plant_time_step))
    mux = builder.AddNamedSystem("desired_state_mux", Multiplexer([12, 12]))
    builder.Connect(ik.joint_velocities_output, integrator.get_input_port())
    builder.Connect(integrator.get_output_port(), ik.joint_positions_input)
    builder.Connect(integrator.get_output_port(), mux.get_input_port(0))
    builder.Connect(ik.joint_velocities_output, mux.get_input_port(1))
    return ik, integrator, mux.get_output_port()


def set_joint_command(integrator_context, q: np.ndarray) -> None:
    """Sets the commanded joint positions held by AddFootIK's integrator (its context)."""
    integrator_context.SetDiscreteState(np.asarray(q, float))
