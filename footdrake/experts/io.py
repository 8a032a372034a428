"""Demonstration files (``footdrake-demos/1``): save and load a DemoSet, exactly.

JSON layout::

    {
      "format": "footdrake-demos/1",
      "crawl": {CrawlConfig fields}, "candidates": {CandidateConfig fields},
      "perception": {PerceptionConfig fields},
      "terrains": {"<name>": <footdrake-terrain/1 document>, ...},
      "demonstrations": [
        {"terrain": "<name>", "height_map_seed": 3, "goal": [x, y],
         "state": {"p_WF": [[x, y, z] x 4], "p_WB": [x, y, z], "rpy_WB": [r, p, y],
                   "swing_leg": 2},
         "candidates": [[x, y, z], ...], "reachable": [true, ...], "chosen": 17,
         "expert": "oracle"},
        ...
      ]
    }

Each terrain is stored once, in the table; demonstrations refer to it by name.  Floats are
written with Python's shortest round-trip repr, so load(save(d)) reproduces every number
bit for bit.  Loading validates everything and reports the first problem as an InputError
naming the file and the field (for example ``demonstrations[3].chosen``).
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import numpy as np

from footdrake.errors import InputError
from footdrake.experts.dataset import DEMOS_FORMAT, Demonstration, DemoSet
from footdrake.gait.crawl import CrawlConfig
from footdrake.io import (
    atomic_write_json,
    check_format,
    config_from_json,
    describe_json_value,
    is_finite_json_number,
    is_json_int,
    is_json_number,
    load_json,
)
from footdrake.planning.candidates import CandidateConfig
from footdrake.planning.state import RobotState
from footdrake.terrain.heightmap import PerceptionConfig
from footdrake.terrain.io import terrain_from_dict, terrain_to_dict
from footdrake.terrain.terrain import Terrain

EXPERTS: tuple[str, ...] = ("oracle", "interactive")
_TOP_KEYS = ("format", "crawl", "candidates", "perception", "terrains", "demonstrations")
_DEMO_KEYS = ("terrain", "height_map_seed", "goal", "state", "candidates", "reachable",
              "chosen", "expert")
_STATE_KEYS = ("p_WF", "p_WB", "rpy_WB", "swing_leg")


# ----------------------------------------------------------------------------- save


def _config_dict(cfg) -> dict:
    return {f.name: getattr(cfg, f.name) for f in dataclasses.fields(cfg)}


def demos_to_dict(demoset: DemoSet) -> dict:
    """The DemoSet as a ``footdrake-demos/1`` document.

    Raises:
      ValueError: two different terrains share a name (the table is keyed by name).
    """
    terrains: dict[str, dict] = {}
    seen: dict[str, Terrain] = {}
    demos = []
    for i, d in enumerate(demoset.demonstrations):
        t = d.terrain
        if t.name in seen:
            if seen[t.name] is not t and terrain_to_dict(seen[t.name]) != terrain_to_dict(t):
                raise ValueError(f"demonstrations[{i}]: two different terrains are named "
                                 f"{t.name!r}; terrain names must be unique in a demo file")
        else:
            seen[t.name] = t
            terrains[t.name] = terrain_to_dict(t)
        demos.append({
            "terrain": t.name,
            "height_map_seed": int(d.height_map_seed),
            "goal": [float(v) for v in np.asarray(d.goal_xy, float).reshape(2)],
            "state": d.state.to_dict(),
            "candidates": np.asarray(d.candidates_p_WF, float).tolist(),
            "reachable": [bool(v) for v in np.asarray(d.reachable)],
            "chosen": int(d.chosen),
            "expert": str(d.expert),
        })
    return {"format": DEMOS_FORMAT, "crawl": _config_dict(demoset.crawl),
            "candidates": _config_dict(demoset.candidates),
            "perception": _config_dict(demoset.perception), "terrains": terrains,
            "demonstrations": demos}


def save_demos(demoset: DemoSet, path: str | os.PathLike) -> None:
    """Writes ``demoset`` to ``path`` atomically (never a half-written file)."""
    atomic_write_json(path, demos_to_dict(demoset))


# ----------------------------------------------------------------------------- load


_describe = describe_json_value


def _check_keys(src: str, field: str, obj: Any, required: tuple[str, ...],
                optional: tuple[str, ...] = ()) -> dict:
    if not isinstance(obj, dict):
        raise InputError(src, field or "(top level)", f"expected an object, got {_describe(obj)}")
    prefix = f"{field}." if field else ""
    allowed = required + optional
    for key in obj:
        if key not in allowed:
            raise InputError(src, f"{prefix}{key}", f"unknown key (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in obj:
            raise InputError(src, f"{prefix}{key}", "missing required field")
    return obj


def _int(src: str, field: str, v: Any, lo: int | None = None, hi: int | None = None) -> int:
    if not is_json_int(v):
        raise InputError(src, field, f"expected an integer, got {_describe(v)}")
    if lo is not None and v < lo:
        raise InputError(src, field, f"must be >= {lo}, got {v}")
    if hi is not None and v > hi:
        raise InputError(src, field, f"must be <= {hi}, got {v}")
    return int(v)


def _array(src: str, field: str, v: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    """A nested list of finite numbers of the given shape (None: any length >= 1)."""
    def walk(x, depth: int, where: str):
        want = shape[depth]
        if not isinstance(x, list):
            raise InputError(src, where, f"expected a list, got {_describe(x)}")
        if want is None and not x:
            raise InputError(src, where, "expected a non-empty list")
        if want is not None and len(x) != want:
            raise InputError(src, where, f"expected {want} elements, got {len(x)}")
        for i, e in enumerate(x):
            w = f"{where}[{i}]"
            if depth + 1 < len(shape):
                walk(e, depth + 1, w)
            elif not is_json_number(e):
                raise InputError(src, w, f"expected a number, got {_describe(e)}")
            elif not is_finite_json_number(e):
                raise InputError(src, w, f"must be finite, got {e!r}")
    walk(v, 0, field)
    return np.array(v, dtype=float)


def _state(src: str, field: str, obj: Any) -> RobotState:
    _check_keys(src, field, obj, _STATE_KEYS)
    p_WF = _array(src, f"{field}.p_WF", obj["p_WF"], (4, 3))
    p_WB = _array(src, f"{field}.p_WB", obj["p_WB"], (3,))
    rpy = _array(src, f"{field}.rpy_WB", obj["rpy_WB"], (3,))
    leg = _int(src, f"{field}.swing_leg", obj["swing_leg"], 0, 3)
    return RobotState(p_WF, p_WB, rpy, leg)


def _terrains(src: str, obj: Any) -> dict[str, Terrain]:
    if not isinstance(obj, dict):
        raise InputError(src, "terrains", f"expected an object (name -> terrain), got "
                         f"{_describe(obj)}")
    out = {}
    for name, doc in obj.items():
        field = f"terrains.{name}"
        try:
            t = terrain_from_dict(doc, src)
        except InputError as e:
            raise InputError(src, f"{field}.{e.field}", e.message) from None
        if t.name != name:
            raise InputError(src, f"{field}.name",
                             f"must equal its key in the terrain table, got {t.name!r}")
        out[name] = t
    return out


ON_TERRAIN_MARGIN = 1.0
"""How far [m] a demonstration's positions may lie outside its terrain's bounding box (of
start, goal and boxes), in xy and above the highest box top or below the ground."""


def _on_terrain(src: str, field: str, p: np.ndarray, terrain: Terrain) -> None:
    """InputError unless the positions ``p`` (..., 2) or (..., 3) lie on or near
    ``terrain`` (ON_TERRAIN_MARGIN): a demonstration from far off its map is corrupt."""
    lo, hi = terrain.bounds_xy(ON_TERRAIN_MARGIN)
    flat = np.asarray(p, float).reshape(-1, p.shape[-1])
    out = ((flat[:, :2] < lo) | (flat[:, :2] > hi)).any(1)
    if flat.shape[1] == 3:
        top = max([b.top for b in terrain.boxes], default=0.0)
        out |= (flat[:, 2] < -ON_TERRAIN_MARGIN) | (flat[:, 2] > top + ON_TERRAIN_MARGIN)
    if out.any():
        k = int(out.argmax())
        where = field if p.ndim == 1 else f"{field}[{k}]"
        raise InputError(src, where, f"{flat[k].tolist()} lies more than {ON_TERRAIN_MARGIN:g} m "
                         f"off terrain {terrain.name!r}")


def _demonstration(src: str, i: int, obj: Any, terrains: dict[str, Terrain],
                   n_candidates: int) -> Demonstration:
    field = f"demonstrations[{i}]"
    _check_keys(src, field, obj, _DEMO_KEYS)
    name = obj["terrain"]
    if not isinstance(name, str):
        raise InputError(src, f"{field}.terrain", f"expected a terrain name, got {_describe(name)}")
    if name not in terrains:
        raise InputError(src, f"{field}.terrain",
                         f"unknown terrain {name!r} (not in the file's terrain table)")
    seed = _int(src, f"{field}.height_map_seed", obj["height_map_seed"], 0)
    goal = _array(src, f"{field}.goal", obj["goal"], (2,))
    state = _state(src, f"{field}.state", obj["state"])
    cands = _array(src, f"{field}.candidates", obj["candidates"], (None, 3))
    terrain = terrains[name]
    _on_terrain(src, f"{field}.goal", goal, terrain)
    for part in ("p_WF", "p_WB"):
        _on_terrain(src, f"{field}.state.{part}", getattr(state, part), terrain)
    _on_terrain(src, f"{field}.candidates", cands, terrain)
    bad = np.abs(state.rpy_WB) > 2 * math.pi
    if bad.any():
        k = int(bad.argmax())
        raise InputError(src, f"{field}.state.rpy_WB[{k}]",
                         f"must be within +-2 pi, got {state.rpy_WB[k]!r}")
    if len(cands) != n_candidates:
        raise InputError(src, f"{field}.candidates",
                         f"expected {n_candidates} candidates (candidates.grid_x * grid_y), "
                         f"got {len(cands)}")
    reach = obj["reachable"]
    if not isinstance(reach, list) or len(reach) != len(cands):
        raise InputError(src, f"{field}.reachable",
                         f"expected a list of {len(cands)} booleans, got {_describe(reach)}")
    for j, r in enumerate(reach):
        if not isinstance(r, bool):
            raise InputError(src, f"{field}.reachable[{j}]",
                             f"expected true or false, got {_describe(r)}")
    reachable = np.array(reach, dtype=bool)
    chosen = _int(src, f"{field}.chosen", obj["chosen"])
    if not 0 <= chosen < len(cands):
        raise InputError(src, f"{field}.chosen",
                         f"out of range: {chosen} (there are {len(cands)} candidates)")
    if not reachable[chosen]:
        raise InputError(src, f"{field}.chosen", f"candidate {chosen} is not reachable")
    expert = obj["expert"]
    if expert not in EXPERTS:
        raise InputError(src, f"{field}.expert",
                         f"expected one of {', '.join(EXPERTS)}, got {_describe(expert)}")
    return Demonstration(terrain=terrains[name], height_map_seed=seed, goal_xy=goal,
                         state=state, candidates_p_WF=cands, reachable=reachable,
                         chosen=chosen, expert=expert)


def demos_from_dict(doc: Any, source: str) -> DemoSet:
    """A DemoSet from a parsed ``footdrake-demos/1`` document, validated.

    Raises:
      InputError(source, field, message) for a wrong format, an unknown or missing key, a
      wrong type or shape, a non-finite number, an unknown terrain reference, or a chosen
      candidate that is out of range or unreachable.
    """
    src = str(source)
    check_format(src, doc, DEMOS_FORMAT)
    _check_keys(src, "", doc, _TOP_KEYS)
    crawl = config_from_json(CrawlConfig, doc["crawl"], src, "crawl")
    cand = config_from_json(CandidateConfig, doc["candidates"], src, "candidates")
    perception = config_from_json(PerceptionConfig, doc["perception"], src, "perception")
    terrains = _terrains(src, doc["terrains"])
    raw = doc["demonstrations"]
    if not isinstance(raw, list):
        raise InputError(src, "demonstrations", f"expected a list, got {_describe(raw)}")
    demos = tuple(_demonstration(src, i, d, terrains, cand.count)
                  for i, d in enumerate(raw))
    return DemoSet(demonstrations=demos, crawl=crawl, candidates=cand, perception=perception)


def load_demos(path: str | os.PathLike) -> DemoSet:
    """Reads and validates a demonstration file; every problem is an InputError naming the
    file and the field."""
    return demos_from_dict(load_json(path), str(path))
