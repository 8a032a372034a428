"""Collecting expert demonstrations (section III.B, IV.B): states, candidate sets, choices.

The paper collects 29 demonstrations on terrains other than the four test terrains.  Here
the oracle walks each training terrain kinematically (the transition model, no physics)
from the terrain's start pose, seeing the perceived height map as a planner would;
``count`` of the visited states, spread over the terrains and along each walk, become
demonstrations: the state, the candidates on the perceived map and the oracle's choice.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from footdrake.errors import InputError
from footdrake.experts.dataset import Demonstration, DemoSet
from footdrake.experts.oracle import OracleConfig, OraclePolicy, Rollout, rollout, start_state
from footdrake.gait.crawl import CrawlConfig
from footdrake.planning.candidates import CandidateConfig
from footdrake.terrain.builtin import UNSEEN_NAMES
from footdrake.terrain.heightmap import PerceptionConfig
from footdrake.terrain.terrain import Terrain

TEST_TERRAIN_NAMES: tuple[str, ...] = UNSEEN_NAMES
"""The unseen test terrains, the paper's four and the rough set: never demonstration
terrains (DESIGN.md section 4)."""
DEFAULT_COUNT = 29
FEATURE_HEIGHT_RANGE = 0.005
"""A candidate set "touches terrain features" when its true heights span more than this [m]
or a candidate lies within the oracle's edge_safe of a step edge."""


def check_demonstration_terrains(terrains: list[Terrain], allow_test_terrains: bool = False,
                                 source: str = "--terrains") -> None:
    """Refuses an empty list, the test terrains (unless allowed) and two different
    terrains with one name (InputError)."""
    if not terrains:
        raise InputError(source, "(list)", "no terrains given")
    seen: dict[str, Terrain] = {}
    for t in terrains:
        if t.name in TEST_TERRAIN_NAMES and not allow_test_terrains:
            raise InputError(source, t.name,
                             "is a test terrain; demonstrations come from training terrains only "
                             "(the paper's protocol)")
        if t.name in seen and seen[t.name] != t:
            raise InputError(source, t.name, "two different terrains have this name")
        seen[t.name] = t


def unique_terrains(terrains: list[Terrain]) -> list[Terrain]:
    """The terrains with repeated ones dropped (first occurrence kept)."""
    out, names = [], set()
    for t in terrains:
        if t.name not in names:
            names.add(t.name)
            out.append(t)
    return out


def allocate(count: int, available: list[int], rng: np.random.Generator) -> list[int]:
    """Splits ``count`` over terrains as evenly as ``available`` (states per terrain)
    allows; the remainder goes to a seeded random choice of terrains."""
    n = len(available)
    alloc = [0] * n
    left = int(count)
    while left > 0:
        open_ = [i for i in range(n) if alloc[i] < available[i]]
        if not open_:
            break
        if left >= len(open_):
            for i in open_:
                alloc[i] += 1
            left -= len(open_)
        else:
            for i in sorted(rng.choice(open_, size=left, replace=False).tolist()):
                alloc[i] += 1
            left = 0
    return alloc


def spread_choice(indices: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """k of ``indices`` (sorted), one drawn at random from each of k consecutive chunks:
    spread along the walk."""
    indices = np.sort(np.asarray(indices, int))
    if k >= len(indices):
        return indices
    return np.array([int(rng.choice(chunk)) for chunk in np.array_split(indices, k)])


def featured_states(oracle: OraclePolicy, walk: Rollout) -> np.ndarray:
    """(T,) whether each decision's candidate set touches terrain features (true heights
    not all equal, or a candidate near a step edge)."""
    out = []
    for c in walk.candidates:
        h = oracle.field.support_height_at(c.p_WF[:, :2])
        near = oracle.field.edge_distance(c.p_WF[:, :2]) < oracle.config.edge_safe
        out.append(np.ptp(h) > FEATURE_HEIGHT_RANGE or bool(near.any()))
    return np.array(out, dtype=bool)


def _max_steps(terrain: Terrain, crawl: CrawlConfig) -> int:
    # A steady crawl advances the body a quarter stride per step; allow twice that, +40.
    return int(2 * terrain.length / (0.25 * crawl.stride)) + 40


def prepare_collection(terrains, count, seed, crawl, candidate_config, perception,
                       allow_test_terrains):
    """What every collector does first: default configs, checked terrains, the seeded
    generator and one perception seed per terrain."""
    crawl = crawl or CrawlConfig()
    candidate_config = candidate_config or CandidateConfig()
    perception = perception or PerceptionConfig()
    if int(count) < 1:
        raise InputError("--count", str(count), "must be >= 1")
    check_demonstration_terrains(terrains, allow_test_terrains)
    terrains = unique_terrains(terrains)
    rng = np.random.default_rng(seed)
    hm_seeds = rng.integers(0, 2**31 - 1, size=len(terrains))
    return crawl, candidate_config, perception, terrains, rng, hm_seeds


def collect_oracle_demonstrations(terrains: list[Terrain], count: int = DEFAULT_COUNT,
                                  seed: int = 0, crawl: CrawlConfig | None = None,
                                  candidate_config: CandidateConfig | None = None,
                                  perception: PerceptionConfig | None = None, *,
                                  allow_test_terrains: bool = False,
                                  oracle_config: OracleConfig | None = None,
                                  max_steps: int | None = None,
                                  progress: Callable[[str], None] | None = None) -> DemoSet:
    """``count`` oracle demonstrations on ``terrains`` (deterministic for ``seed``).

    Each terrain is walked by the oracle from its start pose (feet at standing_feet_xy on
    the terrain, body shifted for CRAWL_ORDER[0]) with the transition model, perceiving the
    terrain through ``perception`` with a height-map seed drawn from ``seed``.  Demonstrations
    are spread over the terrains as evenly as possible and, within a terrain, along the walk
    (one per consecutive chunk of decisions), preferring decisions whose candidate set
    touches terrain features.  A decision counts only if the oracle's choice is flagged
    reachable.

    Args:
      allow_test_terrains: permit terrain1..terrain4 (the command line never does).
      max_steps: decisions per terrain walk (default: from the terrain length).
      progress: called with each terrain's name before it is walked.

    Raises:
      InputError: a test terrain without the override, no terrains, count < 1.
    """
    crawl, candidate_config, perception, terrains, rng, hm_seeds = prepare_collection(
        terrains, count, seed, crawl, candidate_config, perception, allow_test_terrains)
    walks, pools = [], []
    for terrain, hm_seed in zip(terrains, hm_seeds, strict=True):
        if progress is not None:
            progress(terrain.name)
        oracle = OraclePolicy(terrain, crawl, candidate_config, config=oracle_config)
        height_map = perception.perceive(terrain, int(hm_seed))
        walk = rollout(oracle, terrain, start_state(terrain, crawl), terrain.goal,
                       max_steps or _max_steps(terrain, crawl), height_map, crawl,
                       candidate_config)
        valid = np.array([bool(c.reachable[k]) for c, k in zip(walk.candidates, walk.chosen,
                                                                 strict=True)], dtype=bool)
        featured = featured_states(oracle, walk) & valid
        walks.append(walk)
        pools.append((np.flatnonzero(featured), np.flatnonzero(valid)))
    alloc = allocate(int(count), [len(p[1]) for p in pools], rng)
    demos = []
    for terrain, hm_seed, walk, (feat, valid), k in zip(terrains, hm_seeds, walks, pools, alloc,
                                                         strict=True):
        if k == 0:
            continue
        if len(feat) >= k:
            picked = spread_choice(feat, k, rng)
        else:  # not enough feature states: all of them, then flat ones spread along the walk
            rest = np.setdiff1d(valid, feat)
            picked = np.sort(np.concatenate([feat, spread_choice(rest, k - len(feat), rng)]))
        for t in picked.tolist():
            c = walk.candidates[t]
            demos.append(Demonstration(
                terrain=terrain, height_map_seed=int(hm_seed),
                goal_xy=np.asarray(terrain.goal, float), state=walk.states[t],
                candidates_p_WF=np.array(c.p_WF), reachable=np.array(c.reachable),
                chosen=int(walk.chosen[t]), expert="oracle"))
    return DemoSet(demonstrations=tuple(demos), crawl=crawl, candidates=candidate_config,
                   perception=perception)


def demos_per_terrain(demoset: DemoSet) -> dict[str, int]:
    """Number of demonstrations per terrain name, in order of first appearance."""
    out: dict[str, int] = {}
    for d in demoset.demonstrations:
        out[d.terrain.name] = out.get(d.terrain.name, 0) + 1
    return out
