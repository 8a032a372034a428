"""BodyPoseOptimizer: gait/body_pose.py's program, solved with Drake InverseKinematics."""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import ComInPolyhedronConstraint, InverseKinematics
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import SnoptSolver, SolverOptions

from footdrake.gait.body_pose import (
    BODY_BOTTOM_CORNERS,
    KNEE_IN_THIGH,
    SHANK_MIDDLE,
    BodyPose,
    BodyPoseConfig,
    inward_halfplanes,
    terrain_following_target,
)
from footdrake.gait.crawl import stance_triangle
from footdrake.robot.kinematics import feet_in_body, nearest_leg_angles
from footdrake.robot.model import (
    BODY_NAME,
    FOOT_FRAMES,
    FOOT_RADIUS,
    JOINT_LIMITS,
    JOINT_NAMES,
    LEG_RADIUS,
    LEGS,
    SHANK_LENGTH,
    THIGH_LENGTH,
    urdf_path,
)


class BodyPoseOptimizer:
    """Solves BodyPoseConfig's program (the module docstring) with SNOPT.

    The plant (a floating-base copy of the model) is built once; each solve builds a
    small InverseKinematics program on it, because the support triangle, the footholds
    and the clearance bounds change from step to step.
    """

    def __init__(self, config: BodyPoseConfig | None = None):
        self.config = config or BodyPoseConfig()
        plant = MultibodyPlant(0.0)
        Parser(plant).AddModels(str(urdf_path()))
        plant.Finalize()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        body = plant.GetBodyByName(BODY_NAME)
        self._body_frame = body.body_frame()
        self._quat = body.floating_positions_start()  # w x y z, then x y z
        self._joint_index = np.array([plant.GetJointByName(n).position_start()
                                      for n in JOINT_NAMES])
        self._foot_frames = [plant.GetFrameByName(f) for f in FOOT_FRAMES]
        self._hip_frames = [plant.GetBodyByName(f"{leg}_hip").body_frame() for leg in LEGS]
        self._thigh_frames = [plant.GetBodyByName(f"{leg}_thigh").body_frame() for leg in LEGS]
        self._shank_frames = [plant.GetBodyByName(f"{leg}_shank").body_frame() for leg in LEGS]
        self._solver = SnoptSolver()
        self._options = SolverOptions()
        self._options.SetOption(SnoptSolver.id(), "Major iterations limit", 200)

    def solve(self, p_WF: np.ndarray, swing_leg: int, p_WF_target: np.ndarray, height_map,
              p_WB_guess: np.ndarray, rpy_guess: np.ndarray, body_height: float,
              max_tilt: float, rounds: int = 2) -> BodyPose:
        """The body pose held while ``swing_leg`` swings from p_WF[swing_leg] to
        ``p_WF_target`` (contact points), the other feet standing on p_WF (4, 3).

        ``p_WB_guess``, ``rpy_guess``: the crawl formula's pose, the initial guess and the
        xy the cost pulls toward.  The clearance bounds come from the map around the
        points' positions in the guess, then (``rounds`` > 1) around the solution's.  Where
        no pose keeps them, the program is solved without them (BodyPose.clear False).
        """
        cfg = self.config
        p_WF = np.asarray(p_WF, float)
        yaw = float(rpy_guess[2])
        z_star, rpy_star = terrain_following_target(
            height_map, p_WB_guess[:2], yaw, body_height, cfg.lookahead, max_tilt)
        p_star = np.array([p_WB_guess[0], p_WB_guess[1], z_star])
        q_guess = self._positions(p_WB_guess, rpy_guess, p_WF)
        q0 = q_guess[self._joint_index].copy()
        pose, x = None, q_guess
        for _ in range(max(rounds, 1)):
            result, q_var = self._solve_once(p_WF, swing_leg, p_WF_target, p_star, rpy_star,
                                             q0, x, self._clearance_bounds(x, height_map))
            if not result.is_success():
                break
            x = result.GetSolution(q_var)
            pose = self._pose(x, clear=True)
        if pose is None:
            # No pose keeps every point clear of the map (a knee between a foot and the
            # riser it stands by): keep the support, the limits and the reach without them.
            result, q_var = self._solve_once(p_WF, swing_leg, p_WF_target, p_star, rpy_star,
                                             q0, q_guess, [])
            pose = self._pose(result.GetSolution(q_var), clear=False,
                              success=result.is_success())
        return pose

    # -- the program -------------------------------------------------------------------

    def _solve_once(self, p_WF, swing_leg, p_WF_target, p_star, rpy_star, q0, x_guess,
                    clearance_bounds):
        cfg = self.config
        plant, context = self._plant, self._context
        ik = InverseKinematics(plant, context, with_joint_limits=False)
        q = ik.q()
        prog = ik.get_mutable_prog()
        W = plant.world_frame()
        lift = np.array([0.0, 0.0, FOOT_RADIUS])
        tol = 2e-4
        for leg, frame in enumerate(self._foot_frames):
            p = p_WF[leg] + lift
            ik.AddPositionConstraint(frame, np.zeros(3), W, p - tol, p + tol
                                     ).evaluator().set_description(f"{LEGS[leg]} foot")
        # The heading stays the planner's: the body's x axis in the vertical plane through it.
        yaw = float(rpy_star[2])
        ik.AddAngleBetweenVectorsConstraint(W, np.array([-np.sin(yaw), np.cos(yaw), 0.0]),
                                            self._body_frame, np.array([1.0, 0.0, 0.0]),
                                            0.5 * np.pi, 0.5 * np.pi
                                            ).evaluator().set_description("heading")
        # The swing foot's target within reach of its hip, from the pose held.
        reach = THIGH_LENGTH + SHANK_LENGTH - cfg.reach_margin
        ik.AddPointToPointDistanceConstraint(
            self._hip_frames[swing_leg], np.zeros(3), W,
            np.asarray(p_WF_target, float) + lift, 0.04, reach
        ).evaluator().set_description("swing target reach")
        # Joint limits, narrowed.
        lim = JOINT_LIMITS.reshape(12, 2)
        prog.AddBoundingBoxConstraint(lim[:, 0] + cfg.limits_margin,
                                      lim[:, 1] - cfg.limits_margin, q[self._joint_index])
        # The centre of mass inside the stance triangle, by the margin.
        tri = stance_triangle(p_WF, swing_leg)
        A, lb = inward_halfplanes(tri, cfg.com_margin)
        com = ComInPolyhedronConstraint(plant, None, W, np.column_stack([A, np.zeros(3)]),
                                        lb, np.full(3, np.inf), context)
        com.set_description("centre of mass")
        prog.AddConstraint(com, q)
        # Knees, shank middles and the body's bottom above the perceived map.
        for frame, p_F, h in clearance_bounds:
            low = np.array([-np.inf, -np.inf, h + cfg.clearance + LEG_RADIUS])
            ik.AddPositionConstraint(frame, p_F, W, low, np.full(3, np.inf)
                                     ).evaluator().set_description(f"{frame.name()} clearance")
        # Costs: body position and attitude toward the terrain-following target, posture.
        ik.AddPositionCost(W, p_star, self._body_frame, np.zeros(3),
                           np.diag([cfg.xy_weight, cfg.xy_weight, cfg.height_weight]))
        ik.AddOrientationCost(W, RotationMatrix(RollPitchYaw(rpy_star)), self._body_frame,
                              RotationMatrix(), cfg.tilt_weight)
        prog.AddQuadraticErrorCost(cfg.posture_weight * np.eye(12), q0, q[self._joint_index])
        result = self._solver.Solve(prog, x_guess, self._options)
        self.last_program = prog  # for diagnostics: result.GetInfeasibleConstraintNames(prog)
        return result, q

    def _clearance_bounds(self, x: np.ndarray, height_map):
        """(frame, point in frame, map height) of every clearance point at positions x: the
        perceived support within 1.5 cm of where the point is."""
        plant, context = self._plant, self._context
        plant.SetPositions(context, x)
        W = plant.world_frame()
        groups = [(f, KNEE_IN_THIGH) for f in self._thigh_frames] + \
                 [(f, SHANK_MIDDLE) for f in self._shank_frames] + \
                 [(self._body_frame, p) for p in BODY_BOTTOM_CORNERS]
        xy = np.array([plant.CalcPointsPositions(context, frame, p_F.reshape(3, 1), W)[:2, 0]
                       for frame, p_F in groups])
        heights = height_map.support_height(xy, 0.015)
        return [(frame, p_F, float(h)) for (frame, p_F), h in zip(groups, heights, strict=True)]

    def _positions(self, p_WB, rpy_WB, p_WF) -> np.ndarray:
        """The plant's positions for the body at (p_WB, rpy_WB) and the closed-form legs."""
        x = np.zeros(self._plant.num_positions())
        quat = RollPitchYaw(np.asarray(rpy_WB, float)).ToQuaternion()
        x[self._quat:self._quat + 4] = quat.wxyz()
        x[self._quat + 4:self._quat + 7] = p_WB
        x[self._joint_index] = nearest_leg_angles(feet_in_body(p_WF, p_WB, rpy_WB)).reshape(12)
        return x

    def _pose(self, x: np.ndarray, clear: bool, success: bool = True) -> BodyPose:
        quat = x[self._quat:self._quat + 4]
        R = RotationMatrix(Quaternion(quat / np.linalg.norm(quat)))
        return BodyPose(x[self._quat + 4:self._quat + 7].copy(), RollPitchYaw(R).vector(),
                        x[self._joint_index].copy(), bool(success), clear)
