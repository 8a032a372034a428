"""Typed configuration of a walk (loadable with pydrake.common.yaml.yaml_load_typed)."""


import dataclasses
from dataclasses import dataclass, field

from footdrake.errors import check_choice, check_ranges
from footdrake.gait.body_pose import BodyPoseConfig
from footdrake.gait.crawl import CrawlConfig
from footdrake.gait.liftoff import LiftoffConfig
from footdrake.monitor.events import MonitorConfig
from footdrake.planning.candidates import CandidateConfig
from footdrake.planning.crossing import CrossConfig
from footdrake.planning.heading import AvoidConfig
from footdrake.planning.step_planner import BODY_STARTS, RECOVERY_BODY_DROP, RECOVERY_TURN
from footdrake.sim.faults import FaultConfig
from footdrake.terrain.heightmap import PerceptionConfig


@dataclass
class PlantConfig:
    """The physics: DESIGN.md section 6's measured choices."""

    time_step: float = 0.002
    discrete_contact_approximation: str = "sap"
    contact_model: str = "point"
    kp: float = 40.0
    """Proportional gain of every joint's built-in PD actuator [N m / rad].  40 (with kd
    1.0) collided 10 % less than 20 (with 0.5) on the training terrains and succeeded as
    often or more (CHANGELOG.md)."""
    kd: float = 1.0
    """Derivative gain [N m s / rad]."""
    friction: float = 1.0
    """Coulomb friction coefficient between the robot and the terrain.  Drake combines
    the two geometries' coefficients (2 m1 m2 / (m1 + m2)); the robot's are 1, so the
    terrain gets f / (2 - f) and the pair has f (terrain/scene.AddTerrain)."""

    DISCRETE_CONTACT_APPROXIMATIONS = ("sap", "similar", "lagged")
    """Drake's discrete contact approximations the walk accepts (TAMSI is deprecated)."""
    CONTACT_MODELS = ("point", "hydroelastic_with_fallback")
    """Drake's contact models the walk accepts: the terrain's boxes and the robot carry no
    hydroelastic properties, so strict "hydroelastic" has nothing to work with."""

    def __post_init__(self):
        check_ranges(self, {"time_step": (0, 0.01, "open"), "kp": (0, 1e4, "open"),
                            "kd": (0, 1e3), "friction": (0, 1.9)})
        check_choice(self, "discrete_contact_approximation", self.DISCRETE_CONTACT_APPROXIMATIONS)
        check_choice(self, "contact_model", self.CONTACT_MODELS)


@dataclass
class StartConfig:
    """How a run's seed perturbs the start pose."""

    position_jitter: float = 0.02
    """Half-width of the uniform start-position perturbation [m]."""
    yaw_jitter_deg: float = 3.0
    """Half-width of the uniform start-yaw perturbation [deg]."""

    def __post_init__(self):
        check_ranges(self, {"position_jitter": (0, 0.5), "yaw_jitter_deg": (0, 180)})


@dataclass
class GiveUpConfig:
    """When a walk that makes no progress ends early, as a person would stop it.

    At a re-placement (a fall, or a stuck robot), the walk gives up when it is the
    ``replacements``-th within ``within`` seconds and the body has advanced less than
    ``progress`` metres toward the goal since the first of them.  The run's record then
    says ``gave_up``; it did not reach the goal and its falls stay counted.  The defaults
    stop a robot re-placed three times within 20 s on the same 5 cm; no run of the
    experiment on terrain1-4 gives up with them (docs/results.md).  ``replacements: 0``
    never gives up.
    """

    replacements: int = 3
    within: float = 20.0
    """[s]"""
    progress: float = 0.05
    """[m]"""

    def __post_init__(self):
        check_ranges(self, {"replacements": (0, 1000), "within": (0, 1e4, "open"),
                            "progress": (0, 100)})


def gives_up(replacements: list[tuple[float, float]], config: GiveUpConfig) -> bool:
    """Whether a walk whose re-placements so far were at ``replacements``, (time [s],
    progress [m]) each, the last one just now, gives up (GiveUpConfig)."""
    k = int(config.replacements)
    if k < 1 or len(replacements) < k:
        return False
    (t0, p0), (t1, p1) = replacements[-k], replacements[-1]
    return t1 - t0 <= config.within and p1 - p0 < config.progress


@dataclass
class SimConfig:
    """Everything that defines a walk besides terrain, policy and seed."""

    plant: PlantConfig = field(default_factory=PlantConfig)
    crawl: CrawlConfig = field(default_factory=CrawlConfig)
    candidates: CandidateConfig = field(default_factory=CandidateConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    start: StartConfig = field(default_factory=StartConfig)
    faults: FaultConfig = field(default_factory=FaultConfig)
    """A payload, a weak leg, a perception bias and pushes (sim/faults.py); none by
    default."""
    give_up: GiveUpConfig = field(default_factory=GiveUpConfig)
    """When a walk that makes no progress ends early (GiveUpConfig)."""
    body_pose: BodyPoseConfig = field(default_factory=BodyPoseConfig)
    """The body pose each swing holds, from one optimisation over the floating base and
    the twelve joints (gait/body_pose.py) when ``enabled``; off by default (the crawl's
    formula, gait/crawl.body_pose_for_step)."""
    liftoff: LiftoffConfig = field(default_factory=LiftoffConfig)
    """The lift-off gate (gait/liftoff.py): a swing foot stays down, one step period at a
    time, until the measured centre of mass is inside the other feet's triangle; off by
    default."""
    avoid: AvoidConfig = field(default_factory=AvoidConfig)
    """Heading around steps too high to climb, beyond the paper (planning/heading.py):
    where the perceived map shows a step higher than 5 cm in the way to the goal, the
    robot heads down the shortest way around it.  ``avoid: {step_height: 0}`` turns it off
    (as walks were before 2026-12-17's evening).  On terrains whose steps are all lower,
    the built-in ones included, walks are the same with it as without."""
    cross: CrossConfig = field(default_factory=CrossConfig)
    """Crossing high steps at an angle to their risers, beyond the paper
    (planning/crossing.py): where the perceived map shows a step higher than
    ``cross.step_height`` near the feet on the way to the goal, the robot heads
    ``cross.angle`` off the riser's normal; off by default (``step_height: 0``)."""
    ik_period: float = 0.04
    """IK knot spacing [s]: every ik_period the IK solves for the gait's targets one period
    ahead and the joint targets are interpolated toward them.  The crawl's default phase
    durations are multiples of it (knots fall on phase boundaries); others work too."""
    ik_solver: str = "nlopt"
    """The Drake solver behind FootIK's InverseKinematics: "nlopt" or "snopt" (same
    solutions, NLopt about 3x cheaper per solve; see control/ik_system.FootIKSolver)."""
    ik_fallback: str = "nearest"
    """What FootIK commands where IK fails (a foot out of reach or past a joint limit):
    "nearest", every leg as near its target as it goes (robot.kinematics.
    nearest_leg_angles), or "hold", the whole command held still (the experiment as
    reported before 2026-12-17's fourth run).  The default raised the success of proposed,
    lee2006 and ranking on the training terrains by 28 to 43 points and cut their missed
    footholds from 11-16 per run to 1-2 (CHANGELOG.md)."""
    settle_time: float = 0.32
    """Standing time before the first step and after a re-placement [s]."""
    check_period: float = 0.1
    """How often the run loop checks for the goal and for falls [s]."""
    recovery_spacing_scale: float = 1.0
    """When no candidate is reachable even without stability margin, the planner tries the
    grid once more with its spacing scaled by this before the robot counts as stuck
    (planning/step_planner.candidates_with_recovery); 1 (the default, the experiment's)
    does not.  2 cut proposed's falls by a fifth on the training terrains (docs/findings.md)."""
    recovery_body_drop: float = RECOVERY_BODY_DROP
    """When no candidate is reachable even without stability margin, the planner lowers
    the body by half of this, then all of it [m], before the wider grid and before the
    robot counts as stuck; 0 does not (the experiment as reported before 2026-12-17).
    The default, 0.02, raised the success of proposed and lee2006 by 20 points on the
    training terrains (CHANGELOG.md)."""

    recovery_turn: float = RECOVERY_TURN
    """When no candidate is reachable even without stability margin and with the body
    lower, the planner turns the body by 0.04 rad, then 0.08, ... up to this [rad], toward
    the goal first, before the wider grid and before the robot counts as stuck; 0 does not
    (planning/step_planner.candidates_with_recovery; the experiment as reported before
    2026-12-17's second run).  The default, 0.16, cut the falls of proposed, lee2006 and
    ranking by 0.3 to 0.6 per run on the training terrains (CHANGELOG.md)."""

    recovery_other_legs: bool = False
    """When the crawl's next leg has no reachable foothold even after the retries above,
    the planner tries the other three legs, in crawl order, with the same retries, and
    swings the first one that reaches a foothold (the crawl then goes on from that leg)
    before the robot counts as stuck; a leg that handed off its last turn and is stuck
    again does not hand off twice (planning/step_planner.candidates_for_some_leg).  False
    (the default, the experiment's) does not: on the training terrains it cut the falls
    of proposed, lee2006 and ranking by only 0.1 to 0.3 per run and moved no success rate
    beyond the noise (docs/findings.md)."""

    recovery_stance_heading: bool = True
    """When no candidate is reachable even after the turns above, the planner turns the body
    to the heading the stance itself points along (from its hind feet to its front feet),
    brought to within 0.7 rad of the direction to the goal, where that lies beyond
    ``recovery_turn`` of the planned heading, at every body height tried, before the robot
    counts as stuck (planning/step_planner.stance_headings); False does not (the experiment
    as reported before 2026-12-17's third run).  The default, on, raised the success of
    proposed, lee2006 and ranking by 5 to 8 points on the training terrains and cut their
    falls (CHANGELOG.md)."""

    body_start: str = "measured"
    """Where each step's body motion starts: "measured", the body pose the plant reports
    when the step is planned, its heading then turned toward the goal from the measured
    yaw; or "planned", the pose the previous step's plan held (the experiment as reported
    before 2026-12-17's fifth run).  The feet slip a little and the body drifts with them;
    from the planned pose the IK corrects the drift within one knot, which once spun the
    body 58 degrees.  The default raised the success of proposed, lee2006 and ranking on
    the training terrains by 10 to 17 points and cut their falls to 0-0.07 per run
    (planning/step_planner.step_start_pose; CHANGELOG.md)."""

    MADE_BEFORE_IT_EXISTED = {"recovery_spacing_scale": 1.0, "recovery_body_drop": 0.0,
                              "recovery_turn": 0.0, "recovery_other_legs": False,
                              "recovery_stance_heading": False, "ik_fallback": "hold",
                              "body_start": "planned",
                              "give_up": {**dataclasses.asdict(GiveUpConfig()),
                                          "replacements": 0},
                              "avoid": {**dataclasses.asdict(AvoidConfig()), "step_height": 0.0}}
    """What a run record that lacks one of these settings was made with: the behaviour
    before the setting existed, which is not (recovery_body_drop, recovery_turn,
    recovery_stance_heading, ik_fallback, body_start, avoid, give_up) or need not stay
    (recovery_spacing_scale, recovery_other_legs) its default (experiment/evaluate.py
    reads it)."""

    def __post_init__(self):
        check_ranges(self, {"ik_period": (0, 1, "open"), "settle_time": (0, 10),
                            "check_period": (0, 10, "open"),
                            "recovery_spacing_scale": (1, 10),
                            "recovery_body_drop": (0, 0.05), "recovery_turn": (0, 0.5)})
        from footdrake.control.ik_system import FootIK, FootIKSolver  # pydrake: imported late

        check_choice(self, "ik_solver", FootIKSolver.SOLVERS)
        check_choice(self, "ik_fallback", FootIK.FALLBACKS)
        check_choice(self, "body_start", BODY_STARTS)
