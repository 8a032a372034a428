"""Joint targets from body and foot targets, by Drake InverseKinematics."""

from __future__ import annotations

import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import SnoptSolver
from pydrake.systems.framework import BasicVector, LeafSystem

from footdrake.robot.kinematics import rpy_to_matrix
from footdrake.robot.model import (
    BODY_NAME,
    FOOT_FRAMES,
    FOOT_RADIUS,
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
    the previous one (continuity; it also picks the knee branch the initial guess starts
    on).  The program is built once; each solve only updates bounds, cost and guess.
    The closed-form leg IK provides the initial guess.
    """

    def __init__(self, tolerance: float = 1e-4, regularization: float = 1e-3):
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
        self._reg = regularization
        self._cost = self._ik.get_mutable_prog().AddQuadraticErrorCost(
            regularization * np.eye(12), np.zeros(12), self._q)
        self._solver = SnoptSolver()
        self.solve_times: list[float] = []

    def solve(self, p_WB: np.ndarray, rpy_WB: np.ndarray, p_WF: np.ndarray,
              q_previous: np.ndarray | None = None) -> tuple[np.ndarray, bool]:
        """Joint angles (12, JOINT_NAMES order) putting the feet' contact points on
        ``p_WF`` (4, 3) with the body at (p_WB, rpy_WB); and whether IK succeeded."""
        R_WB = rpy_to_matrix(rpy_WB)
        p_BF = (np.asarray(p_WF, float) + [0.0, 0.0, FOOT_RADIUS] - p_WB) @ R_WB
        for c, target in zip(self._constraints, p_BF, strict=True):
            c.evaluator().set_bounds(target - self._tol, target + self._tol)
        q_guess, _ = legs_inverse_kinematics(p_BF)
        q_guess = q_guess.reshape(12)
        q_ref = q_guess if q_previous is None else np.asarray(q_previous, float)
        x_ref = np.empty(12)
        x_ref[self._order] = q_ref
        x_guess = np.empty(12)
        x_guess[self._order] = q_guess
        # Quadratic error cost: reg * |x - x_ref|^2 = x'Qx/2 + b'x + c with Q = 2 reg I.
        self._cost.evaluator().UpdateCoefficients(
            2 * self._reg * np.eye(12), -2 * self._reg * x_ref, self._reg * x_ref @ x_ref)
        t0 = time.perf_counter()
        result = self._solver.Solve(self._ik.prog(), x_guess)
        self.solve_times.append(time.perf_counter() - t0)
        x = result.GetSolution(self._q)
        return x[self._order], bool(result.is_success())


class FootIK(LeafSystem):
    """Turns gait targets into desired joint states for the plant's PD actuators.

    .. pydrake_system::

        name: FootIK
        input_ports:
        - body_pose_desired
        - foot_positions_desired
        output_ports:
        - desired_state

    ``body_pose_desired`` is (x, y, z, roll, pitch, yaw) of the body, ``foot_positions_desired``
    the 12 coordinates of the four feet's contact points (LF RF LH RH), both for the *next*
    knot: the gait previews its targets one ``period`` ahead.  A periodic discrete update
    solves IK (FootIKSolver) for that knot every ``period`` seconds; between knots the
    output interpolates linearly from the previous knot's solution (a first-order hold), so
    the PD targets are continuous while IK runs at a fraction of the plant rate.
    ``desired_state`` is [q_d; v_d] in JOINT_NAMES order (the URDF's actuator order).
    When IK fails the last solution is held and the failure counted.
    """

    def __init__(self, q_initial: np.ndarray, period: float = 0.02, tolerance: float = 1e-4):
        super().__init__()
        self._period = period
        self.solver = FootIKSolver(tolerance)
        self.failures = 0
        self.body_pose_input = self.DeclareVectorInputPort("body_pose_desired", 6)
        self.foot_positions_input = self.DeclareVectorInputPort("foot_positions_desired", 12)
        # State: q at the current knot (12), q at the next knot (12), the current knot's time.
        q0 = np.asarray(q_initial, float)
        self._state_index = self.DeclareDiscreteState(np.concatenate([q0, q0, [0.0]]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self.UpdateIK)
        self.desired_state_output = self.DeclareVectorOutputPort(
            "desired_state", BasicVector(24), self.CalcDesiredState,
            {self.time_ticket(), self.discrete_state_ticket(self._state_index)})

    def UpdateIK(self, context, discrete_state):
        x = context.get_discrete_state(self._state_index).get_value()
        pose = self.body_pose_input.Eval(context)
        p_WF = self.foot_positions_input.Eval(context).reshape(4, 3)
        q_now = x[12:24]  # the knot we have reached
        q_next, ok = self.solver.solve(pose[:3], pose[3:], p_WF, q_now)
        if not ok:
            self.failures += 1
            q_next = q_now
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            np.concatenate([q_now, q_next, [context.get_time()]]))

    def CalcDesiredState(self, context, output):
        x = context.get_discrete_state(self._state_index).get_value()
        v = (x[12:24] - x[:12]) / self._period
        dt = min(context.get_time() - x[24], self._period)
        output.SetFromVector(np.concatenate([x[:12] + v * dt, v]))

    def reset(self, context, q: np.ndarray, t: float) -> None:
        """Holds ``q`` from time ``t`` (after the robot was re-placed)."""
        context.get_mutable_discrete_state(self._state_index).SetFromVector(
            np.concatenate([np.asarray(q, float), np.asarray(q, float), [t]]))
