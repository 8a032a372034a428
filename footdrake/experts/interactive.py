"""The interactive expert: a person picks each foothold (section III.B).

The scene is shown in Drake's Meshcat: the terrain's boxes, the robot as simple shapes
(body box, legs as lines, feet as spheres, the swing foot highlighted) and the candidate
footholds as small spheres, green where reachable, red where not, the nominal one blue,
the current selection large and yellow.  The choice comes from

- Meshcat controls: buttons "next" / "previous" (keys ArrowRight / ArrowLeft) step through
  the reachable candidates, the slider "candidate" jumps to a number, "choose" (Enter)
  takes the selection; or
- a terminal prompt: the candidate grid is printed with numbers and heights and the person
  types a candidate number ("q" ends the session).

Both sources are injectable (``meshcat``, ``input_fn``, ``sleep_fn``) so tests can drive
them programmatically.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable

import numpy as np

from footdrake.experts.dataset import Demonstration, DemoSet
from footdrake.gait.crawl import CrawlConfig
from footdrake.planning.candidates import CandidateConfig, Candidates
from footdrake.planning.state import RobotState
from footdrake.robot.model import BODY_SIZE, FOOT_RADIUS, LEGS, p_BH
from footdrake.terrain.heightmap import HeightMap, PerceptionConfig
from footdrake.terrain.terrain import Terrain

PREFIX = "/footdrake_expert"
BUTTON_NEXT, BUTTON_PREVIOUS, BUTTON_CHOOSE = "next", "previous", "choose"
SLIDER = "candidate"


class StopDemonstrations(Exception):
    """The person ended the session (typed "q" or the input ended)."""


def candidate_grid_text(candidates: Candidates, reference_z: float) -> str:
    """The candidate grid as text, forward (+x of the robot) up, left (+y) on the left:
    each cell shows the candidate number and its height relative to ``reference_z`` in mm;
    unreachable candidates are shown as ``--``."""
    n = len(candidates)
    gx = candidates.grid_x
    gy = -(-n // gx)
    lines = []
    # make_candidates: index = row * grid_x + col, col along the robot's x, row along its y.
    for col in range(gx - 1, -1, -1):
        cells = []
        for row in range(gy - 1, -1, -1):
            i = row * gx + col
            if i >= n:
                continue
            dz = (candidates.p_WF[i, 2] - reference_z) * 1000
            mark = "*" if i == candidates.nominal_index else " "
            label = f"{i:3d}" if candidates.reachable[i] else " --"
            cells.append(f"{label}{mark}{dz:+4.0f}")
        lines.append(" ".join(cells))
    return "\n".join(lines)


class _LineReader:
    """Reads lines from ``input_fn`` on a daemon thread, so that a terminal prompt and
    Meshcat buttons can be waited on together."""

    def __init__(self, input_fn: Callable[[str], str]):
        self._input_fn = input_fn
        self.lines: queue.Queue = queue.Queue()
        self._wanted = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while True:
            self._wanted.wait()
            self._wanted.clear()
            try:
                self.lines.put(self._input_fn(""))
            except EOFError:
                self.lines.put(None)
                return

    def request(self):
        self._wanted.set()


class InteractiveExpert:
    """A person as the expert (a FootholdPolicy named ``interactive``).

    Args:
      meshcat: a pydrake.geometry.Meshcat to show the scene in; None shows nothing.
      input_fn: the terminal prompt (``input``); None to take choices from Meshcat only.
      output_fn: where the prompt's text goes (``print``).
      terrain: the terrain to draw (draw_terrain() can also be called later).
      use_buttons: take choices from the Meshcat controls (default: when meshcat is given).
      poll_interval: seconds between polls of the Meshcat controls.
      sleep_fn: how to wait between polls (tests inject clicks here).
      timeout: seconds to wait for a choice (None: forever); then StopDemonstrations.
    """

    name = "interactive"

    def __init__(self, meshcat=None, input_fn: Callable[[str], str] | None = input,
                 output_fn: Callable[[str], None] = print, terrain: Terrain | None = None,
                 use_buttons: bool | None = None, poll_interval: float = 0.05,
                 sleep_fn: Callable[[float], None] = time.sleep, timeout: float | None = None):
        self.meshcat = meshcat
        self.input_fn = input_fn
        self.output_fn = output_fn
        self.use_buttons = (meshcat is not None) if use_buttons is None else bool(use_buttons)
        if self.use_buttons and meshcat is None:
            raise ValueError("use_buttons needs a meshcat")
        if not self.use_buttons and input_fn is None:
            raise ValueError("no input: give input_fn or a meshcat with buttons")
        self.poll_interval = float(poll_interval)
        self.sleep_fn = sleep_fn
        self.timeout = timeout
        self.decisions = 0
        self._reader: _LineReader | None = None
        self._controls = False
        if meshcat is not None and terrain is not None:
            self.draw_terrain(terrain)

    # --------------------------------------------------------------- Meshcat drawing

    def draw_terrain(self, terrain: Terrain) -> None:
        """Draws the ground and the terrain's boxes."""
        if self.meshcat is None:
            return
        from pydrake.geometry import Box, Rgba
        from pydrake.math import RigidTransform

        mc = self.meshcat
        mc.Delete(f"{PREFIX}/terrain")
        lo, hi = terrain.bounds_xy(0.3)
        size = hi - lo
        mc.SetObject(f"{PREFIX}/terrain/ground", Box(size[0], size[1], 0.002),
                     Rgba(0.75, 0.75, 0.72, 1.0))
        mc.SetTransform(f"{PREFIX}/terrain/ground",
                        RigidTransform([*(0.5 * (lo + hi)), -0.001]))
        for i, b in enumerate(terrain.boxes):
            path = f"{PREFIX}/terrain/box{i}"
            shade = 0.45 + 0.4 * min(b.top / 0.06, 1.0)
            mc.SetObject(path, Box(*b.size), Rgba(0.55 * shade, 0.45 * shade, 0.35, 1.0))
            mc.SetTransform(path, RigidTransform(list(b.center)))
        goal = np.asarray(terrain.goal, float)
        mc.SetObject(f"{PREFIX}/terrain/goal", Box(0.01, 1.0, 0.004), Rgba(0.1, 0.7, 0.2, 1.0))
        mc.SetTransform(f"{PREFIX}/terrain/goal", RigidTransform([goal[0], goal[1], 0.002]))

    def draw_state(self, state: RobotState) -> None:
        """Draws the robot of ``state``: body box, legs as lines from the hips, feet."""
        if self.meshcat is None:
            return
        from pydrake.geometry import Box, Rgba, Sphere
        from pydrake.math import RigidTransform, RollPitchYaw

        mc = self.meshcat
        X_WB = RigidTransform(RollPitchYaw(state.rpy_WB), state.p_WB)
        mc.SetObject(f"{PREFIX}/robot/body", Box(*BODY_SIZE), Rgba(0.2, 0.35, 0.8, 0.6))
        mc.SetTransform(f"{PREFIX}/robot/body", X_WB)
        for i, leg in enumerate(LEGS):
            foot = state.p_WF[i] + [0.0, 0.0, FOOT_RADIUS]
            swing = i == state.swing_leg
            color = Rgba(1.0, 0.5, 0.0, 1.0) if swing else Rgba(0.1, 0.1, 0.1, 1.0)
            mc.SetObject(f"{PREFIX}/robot/{leg}_foot", Sphere(FOOT_RADIUS), color)
            mc.SetTransform(f"{PREFIX}/robot/{leg}_foot", RigidTransform(foot))
            hip = X_WB.multiply(p_BH[i])
            mc.SetLine(f"{PREFIX}/robot/{leg}_leg", np.column_stack([hip, foot]), 3.0, color)

    def draw_candidates(self, candidates: Candidates, selected: int | None) -> None:
        """Draws every candidate: green reachable, red unreachable, blue the nominal one,
        yellow and larger the selection."""
        if self.meshcat is None:
            return
        from pydrake.geometry import Rgba, Sphere
        from pydrake.math import RigidTransform

        mc = self.meshcat
        mc.Delete(f"{PREFIX}/candidates")
        for i, p in enumerate(candidates.p_WF):
            if i == selected:
                shape, color = Sphere(0.009), Rgba(1.0, 0.9, 0.0, 1.0)
            elif not candidates.reachable[i]:
                shape, color = Sphere(0.0035), Rgba(0.8, 0.15, 0.1, 0.5)
            elif i == candidates.nominal_index:
                shape, color = Sphere(0.005), Rgba(0.2, 0.4, 1.0, 1.0)
            else:
                shape, color = Sphere(0.0045), Rgba(0.1, 0.75, 0.2, 1.0)
            path = f"{PREFIX}/candidates/c{i:03d}"
            mc.SetObject(path, shape, color)
            mc.SetTransform(path, RigidTransform(p + [0.0, 0.0, 0.005]))

    # --------------------------------------------------------------- the choice

    def _prompt_text(self, state: RobotState, candidates: Candidates, goal_xy) -> str:
        leg = state.swing_leg
        ahead = float(np.linalg.norm(np.asarray(goal_xy, float)[:2] - state.p_WB[:2]))
        head = (f"decision {self.decisions + 1}: swing leg {LEGS[leg]}, body at "
                f"({state.p_WB[0]:.3f}, {state.p_WB[1]:.3f}), goal {ahead:.2f} m away\n"
                f"candidates (forward up, left on the left; number, * nominal, height in mm "
                f"relative to the swing foot; -- unreachable):")
        return head + "\n" + candidate_grid_text(candidates, float(state.p_WF[leg, 2]))

    def _parse(self, text: str | None, candidates: Candidates, default: int) -> int | None:
        """A typed answer -> a candidate index, or None (with a message) to ask again.
        An empty answer takes ``default`` (shown in brackets), "n" the nominal candidate."""
        if text is None:
            raise StopDemonstrations("input ended")
        text = text.strip().lower()
        if text in ("q", "quit", "exit"):
            raise StopDemonstrations("the expert quit")
        if text == "":
            text = str(default)
        elif text in ("n", "nominal"):
            text = str(candidates.nominal_index)
        try:
            k = int(text)
        except ValueError:
            self.output_fn(f"not a candidate number: {text!r}; type 0-{len(candidates) - 1} "
                           "or q")
            return None
        if not 0 <= k < len(candidates):
            self.output_fn(f"no candidate {k}: type 0-{len(candidates) - 1}")
            return None
        if not candidates.reachable[k]:
            self.output_fn(f"candidate {k} is not reachable; choose a numbered one")
            return None
        return k

    def _ensure_controls(self, n: int) -> None:
        mc = self.meshcat
        if not self._controls:
            mc.AddButton(BUTTON_PREVIOUS, "ArrowLeft")
            mc.AddButton(BUTTON_NEXT, "ArrowRight")
            mc.AddButton(BUTTON_CHOOSE, "Enter")
            mc.AddSlider(SLIDER, 0, n - 1, 1, 0)
            self._controls = True

    def close(self) -> None:
        """Removes the Meshcat controls and drawings."""
        if self.meshcat is not None:
            if self._controls:
                self.meshcat.DeleteAddedControls()
                self._controls = False
            self.meshcat.Delete(PREFIX)

    def choose(self, state: RobotState, candidates: Candidates, height_map: HeightMap | None,
               goal_xy) -> int:
        """Shows the state and asks the person; returns a reachable candidate's index.

        Raises:
          StopDemonstrations: the person typed "q", the input ended or the timeout passed.

        When no candidate is reachable the nominal one is returned without asking.
        """
        reachable = np.flatnonzero(candidates.reachable)
        if len(reachable) == 0:
            # Nothing to choose: the walk goes on with the nominal foothold (no demonstration).
            self.output_fn("no reachable candidate: taking the nominal one")
            return int(candidates.nominal_index)
        sel = (int(candidates.nominal_index) if candidates.reachable[candidates.nominal_index]
               else int(reachable[0]))
        self.draw_state(state)
        self.draw_candidates(candidates, sel)
        if self.input_fn is not None or not self.use_buttons:
            self.output_fn(self._prompt_text(state, candidates, goal_xy))
        if not self.use_buttons:
            while True:
                self.output_fn(f"foothold number [{sel}]: ")
                try:
                    text = self.input_fn("")
                except EOFError:
                    text = None
                k = self._parse(text, candidates, sel)
                if k is not None:
                    self.decisions += 1
                    return k
        return self._choose_with_controls(candidates, reachable, sel)

    def _choose_with_controls(self, candidates: Candidates, reachable: np.ndarray,
                              sel: int) -> int:
        mc = self.meshcat
        self._ensure_controls(len(candidates))
        mc.SetSliderValue(SLIDER, sel)
        clicks = {b: mc.GetButtonClicks(b) for b in (BUTTON_NEXT, BUTTON_PREVIOUS, BUTTON_CHOOSE)}
        slider = sel
        if self.input_fn is not None:
            if self._reader is None:
                self._reader = _LineReader(self.input_fn)
            self.output_fn(f"foothold number [{sel}] (or use the Meshcat controls): ")
            self._reader.request()
        waited = 0.0
        while True:
            now = {b: mc.GetButtonClicks(b) for b in clicks}
            moved = False
            for _ in range(now[BUTTON_NEXT] - clicks[BUTTON_NEXT]):
                sel = int(reachable[(np.searchsorted(reachable, sel, "right")) % len(reachable)])
                moved = True
            for _ in range(now[BUTTON_PREVIOUS] - clicks[BUTTON_PREVIOUS]):
                sel = int(reachable[(np.searchsorted(reachable, sel, "left") - 1)
                                    % len(reachable)])
                moved = True
            value = int(round(mc.GetSliderValue(SLIDER)))
            if not moved and value != slider:
                sel = min(max(value, 0), len(candidates) - 1)
                moved = True
            if moved:
                if candidates.reachable[sel]:
                    self.draw_candidates(candidates, sel)
                else:
                    self.draw_candidates(candidates, None)
                mc.SetSliderValue(SLIDER, sel)
                slider = sel
            chose = now[BUTTON_CHOOSE] > clicks[BUTTON_CHOOSE]
            clicks = now
            if chose:
                if candidates.reachable[sel]:
                    self.decisions += 1
                    return sel
                self.output_fn(f"candidate {sel} is not reachable; choose a green one")
            if self._reader is not None:
                try:
                    text = self._reader.lines.get_nowait()
                except queue.Empty:
                    pass
                else:
                    k = self._parse(text, candidates, sel)
                    if k is not None:
                        self.decisions += 1
                        return k
                    self._reader.request()
            if self.timeout is not None and waited >= self.timeout:
                raise StopDemonstrations("no choice before the timeout")
            self.sleep_fn(self.poll_interval)
            waited += self.poll_interval


class _Recorder:
    """Wraps a policy and records every decision it makes (kept if a walk is cut short)."""

    def __init__(self, policy):
        self.policy = policy
        self.name = getattr(policy, "name", "recorded")
        self.records: list[tuple[RobotState, Candidates, int]] = []

    def choose(self, state, candidates, height_map, goal_xy) -> int:
        k = int(self.policy.choose(state, candidates, height_map, goal_xy))
        self.records.append((state, candidates, k))
        return k


def collect_interactive_demonstrations(expert: InteractiveExpert, terrains: list[Terrain],
                                       count: int, seed: int = 0,
                                       crawl: CrawlConfig | None = None,
                                       candidate_config: CandidateConfig | None = None,
                                       perception: PerceptionConfig | None = None, *,
                                       allow_test_terrains: bool = False) -> DemoSet:
    """Walks each terrain as the oracle collector does (kinematic rollout on the perceived
    map) but with the person choosing every foothold; every choice is a demonstration.

    ``count`` is split over the terrains as evenly as possible; a terrain's walk ends when
    its share is collected or the goal line is crossed.  If the person quits
    (StopDemonstrations) the demonstrations so far are kept.
    """
    from footdrake.experts.collect import (
        _max_steps,
        allocate,
        prepare_collection,
    )
    from footdrake.experts.oracle import rollout, start_state

    crawl, candidate_config, perception, terrains, rng, hm_seeds = prepare_collection(
        terrains, count, seed, crawl, candidate_config, perception, allow_test_terrains)
    alloc = allocate(int(count), [_max_steps(t, crawl) for t in terrains], rng)
    demos: list[Demonstration] = []
    for terrain, hm_seed, k in zip(terrains, hm_seeds, alloc, strict=True):
        if k == 0:
            continue
        expert.draw_terrain(terrain)
        height_map = perception.perceive(terrain, int(hm_seed))
        goal = np.asarray(terrain.goal, float)
        recorder = _Recorder(expert)
        stopped = None
        try:
            rollout(recorder, terrain, start_state(terrain, crawl), goal, k, height_map, crawl,
                    candidate_config)
        except StopDemonstrations as e:
            stopped = e
        for state, c, chosen in recorder.records:
            if c.reachable[chosen]:
                demos.append(Demonstration(terrain=terrain, height_map_seed=int(hm_seed),
                                           goal_xy=goal, state=state,
                                           candidates_p_WF=np.array(c.p_WF),
                                           reachable=np.array(c.reachable), chosen=int(chosen),
                                           expert="interactive"))
        if stopped is not None:
            expert.output_fn(f"stopped: {stopped}; keeping {len(demos)} demonstrations")
            break
    return DemoSet(demonstrations=tuple(demos), crawl=crawl, candidates=candidate_config,
                   perception=perception)
