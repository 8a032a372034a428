"""The lift-off gate: a swing foot stays down until the measured centre of mass is inside
the support triangle of the other three feet (issue 28, "never lift a foot while the
centre of mass is outside the next support triangle").

The crawl's body shift puts the body's *target* inside the triangle with a margin
(CrawlConfig.stability_margin, or the optimised body pose's); the body follows its PD
targets with a lag, and on rough ground the feet it stands on are not where they were
planned.  At the instant a swing would lift off, the FootholdPlanner measures where the
centre of mass and the stance feet are; where the centre of mass is less than ``margin``
inside their triangle, the step waits one more step period and the body moves, over the
crawl's shift duration, by the least horizontal distance that puts the measured centre of
mass twice ``margin`` inside (recentred_swing; the body lags its target by millimetres).
Then it is checked again, at most ``max_waits`` times.  Waiting alone does not help: the
centre of mass is short of the triangle mostly where the plan itself put the body on its
edge (the planner's recovery relaxes the stability margin to 0), and holding that pose
keeps it there (docs/findings.md).  A whole period keeps the planner's ticks and the IK
knots on the phase boundaries, as crawl.settle_height does.  Off by default: measured on
the ladder's development seeds it moves no policy's success beyond the noise
(docs/robot-and-diagram.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from footdrake.errors import check_ranges
from footdrake.gait.crawl import (
    closest_point_in_triangle,
    shrink_triangle,
    stance_triangle,
    support_margin,
)
from footdrake.gait.plan import StepPlan


@dataclass
class LiftoffConfig:
    """The lift-off gate (loadable with yaml_load_typed); off by default."""

    enabled: bool = False
    """Check the measured centre of mass at every lift-off."""
    margin: float = 0.01
    """How far inside the stance feet's triangle the measured centre of mass must be for
    the swing foot to lift [m]."""
    max_waits: int = 2
    """The most step periods one swing waits; then it lifts whatever the margin."""

    def __post_init__(self):
        check_ranges(self, {"margin": (-0.1, 0.1), "max_waits": (0, 10)})


def center_of_mass(p_WBcm: np.ndarray, masses: np.ndarray) -> np.ndarray:
    """(3,) the centre of mass of bodies whose own centres of mass are at p_WBcm (n, 3)
    with ``masses`` (n,)."""
    masses = np.asarray(masses, float)
    return masses @ np.asarray(p_WBcm, float) / masses.sum()


def liftoff_ready(p_WCom: np.ndarray, p_WF: np.ndarray, swing_leg: int,
                  margin: float) -> bool:
    """Whether ``swing_leg`` may lift: the centre of mass p_WCom (3,) is at least
    ``margin`` inside the triangle of the other three feet p_WF (4, 3) (horizontal
    projections: the static stability criterion)."""
    tri = stance_triangle(np.asarray(p_WF, float), swing_leg)
    return bool(support_margin(np.asarray(p_WCom, float)[:2], tri) >= margin)


def recentred_swing(plan: StepPlan, t: float, period: float, p_WCom: np.ndarray,
                    p_WF: np.ndarray, margin: float) -> StepPlan:
    """``plan``, at its lift-off instant ``t``, with its swing one ``period`` later and its
    body moved first: from its swing pose, over the crawl's shift duration, by the least
    horizontal distance that puts the measured centre of mass p_WCom (3,) twice ``margin`` inside
    the triangle of the measured stance feet p_WF (4, 3) (gait.plan.gait_targets); then it
    holds there until the swing.  The step restarts at ``t`` and ends a period later."""
    tri = stance_triangle(np.asarray(p_WF, float), plan.swing_leg)
    p_xy = np.asarray(p_WCom, float)[:2]
    # Twice the margin: the body lags its target by a few millimetres.
    target = closest_point_in_triangle(p_xy, shrink_triangle(tri, 2 * margin))
    p_WB_step = plan.p_WB_step.copy()
    p_WB_step[:2] += target - p_xy
    return replace(plan, t_start=t, duration=plan.t_end + period - t,
                   p_WB_start=plan.p_WB_step, rpy_start=plan.rpy_step, p_WB_step=p_WB_step)
