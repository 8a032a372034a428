"""The gait targets of one StepPlan at every IK knot: computed once per plan, not per knot.

The IK runs on a grid of knots, knot k at time ``k * period`` (a Drake periodic event with
no offset fires at exactly ``0.0 + k * period``), and at each knot it wants the targets
``preview`` seconds ahead.  A plan is in force for about one step, so the targets at all
of its knots are known as soon as the plan is: KnotTargets holds them, and the IK
(control.ik_system.FootIK) solves them in one batch.  The arithmetic is the per-knot one
(``k * period + preview``), so a knot's targets are bit for bit what evaluating the plan
at that knot gives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from footdrake.gait.crawl import CrawlConfig
from footdrake.gait.plan import GaitTargets, StepPlan, gait_targets, placeholder_plan


@dataclass(frozen=True, eq=False)
class KnotTargets:
    """``targets[i]`` is gait_targets(plan, t + preview) for the knot at t = (k_first + i)
    * period: every knot from the plan's start to its end (one more each side, where the
    grid and the plan's times straddle).  ``at(t)`` answers any other time from the plan
    itself.  Small and immutable, like the StepPlan it comes from."""

    plan: StepPlan
    crawl: CrawlConfig
    period: float
    preview: float
    k_first: int
    targets: tuple[GaitTargets, ...]

    def __deepcopy__(self, memo):
        return self  # immutable; see StepPlan.__deepcopy__

    def index(self, t: float) -> int | None:
        """Position in ``targets`` of the knot at time ``t``, or None where ``t`` is not
        one of the table's knot times exactly."""
        k = round(t / self.period)
        i = k - self.k_first
        if 0 <= i < len(self.targets) and k * self.period == t:
            return i
        return None

    def at(self, t: float) -> GaitTargets:
        """The targets wanted at knot time ``t``: the table's entry, or the plan's."""
        i = self.index(t)
        if i is not None:
            return self.targets[i]
        return gait_targets(self.plan, t + self.preview, self.crawl)


def knot_targets(plan: StepPlan, crawl: CrawlConfig, period: float,
                 preview: float) -> KnotTargets:
    """The KnotTargets of ``plan`` on the knot grid of spacing ``period``."""
    k_first = math.floor(plan.t_start / period) - 1
    k_last = math.ceil(plan.t_end / period) + 1
    targets = tuple(gait_targets(plan, k * period + preview, crawl)
                    for k in range(k_first, k_last + 1))
    return KnotTargets(plan, crawl, period, preview, k_first, targets)


def placeholder_knot_targets() -> KnotTargets:
    """A standing plan at the origin on a 1 s grid: the model value of abstract ports."""
    return knot_targets(placeholder_plan(), CrawlConfig(), 1.0, 1.0)
