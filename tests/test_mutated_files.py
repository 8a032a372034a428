"""Seeded random damage to the bundled files: each damaged document loads, or fails with an
InputError naming a field; never with another exception.  And what loads stays usable:
a terrain is perceived, demonstrations rebuild their candidates, a model scores them.

The values are the ones that found real crashes (CHANGELOG.md): finite but absurd
numbers, wrong types, shortened and lengthened lists, deleted keys.
"""

import copy
import json
import random

import numpy as np
import pytest

from footdrake.errors import InputError
from footdrake.experts.io import demos_from_dict
from footdrake.learning.model import default_demos_path, default_model_path, model_from_dict
from footdrake.learning.policies import ValueFunctionPolicy
from footdrake.planning.candidates import make_candidates
from footdrake.terrain.builtin import get_builtin
from footdrake.terrain.io import terrain_from_dict, terrain_to_dict

# An overflow (a RuntimeWarning) means an absurd value got through: fail on it too.
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")

VALUES = [None, True, -1, 0, 1e308, -1e308, "x", [], {}, [1, 2], 3.5, 10**12, -0.0, 1e-9]
N_MUTATIONS = 60


def _paths(doc, rng, path=()):
    yield path
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, rng, path + (k,))
    elif isinstance(doc, list) and doc:
        for i in sorted({0, len(doc) - 1, rng.randrange(len(doc))}):
            yield from _paths(doc[i], rng, path + (i,))


def _mutations(doc, seed):
    """N_MUTATIONS damaged copies of ``doc``, each with one change, and what it was."""
    rng = random.Random(seed)
    paths = [p for p in _paths(doc, rng) if p]
    for _ in range(N_MUTATIONS):
        d, p = copy.deepcopy(doc), rng.choice(paths)
        node = d
        for k in p[:-1]:
            node = node[k]
        r, old = rng.random(), node[p[-1]]
        if r < 0.2 and isinstance(node, dict):
            del node[p[-1]]
            what = "deleted"
        elif r < 0.35 and isinstance(old, list) and old:
            node[p[-1]] = old[:-1] if rng.random() < 0.5 else old + old[:1]
            what = "resized"
        else:
            node[p[-1]] = rng.choice(VALUES)
            what = f"= {node[p[-1]]!r}"
        yield d, f"{'.'.join(map(str, p))} {what}"


def _load_or_input_error(load, doc, change):
    try:
        return load(doc)
    except InputError:
        return None
    except Exception as e:  # noqa: BLE001 - the point: nothing but InputError escapes
        pytest.fail(f"{change}: {type(e).__name__}: {e}")


def test_damaged_terrains_load_and_perceive_or_fail_cleanly():
    from footdrake.sim.config import SimConfig

    perception = SimConfig().perception
    doc = terrain_to_dict(get_builtin("terrain4"))
    for d, change in _mutations(doc, seed=1):
        t = _load_or_input_error(lambda x: terrain_from_dict(x, "t.json"), d, change)
        if t is not None:
            hm = perception.perceive(t, 0)
            assert np.isfinite(hm.heights).all(), f"{change}: non-finite perceived heights"


def test_damaged_demonstrations_load_and_rebuild_or_fail_cleanly():
    doc = json.loads(default_demos_path().read_text())
    for d, change in _mutations(doc, seed=2):
        demos = _load_or_input_error(lambda x: demos_from_dict(x, "d.json"), d, change)
        if demos is None:
            continue
        for demo in demos.demonstrations[::7]:
            c = make_candidates(demo.state, demos.height_map(demo), demos.crawl,
                                demos.candidates)
            assert np.isfinite(c.p_WF).all(), f"{change}: non-finite candidates"


def test_damaged_models_load_and_score_or_fail_cleanly():
    doc = json.loads(default_model_path().read_text())
    demos = demos_from_dict(json.loads(default_demos_path().read_text()), "d.json")
    demo = demos.demonstrations[0]
    hm = demos.height_map(demo)
    c = make_candidates(demo.state, hm, demos.crawl, demos.candidates)
    for d, change in _mutations(doc, seed=3):
        model = _load_or_input_error(lambda x: model_from_dict(x, "m.json"), d, change)
        if model is None:
            continue
        policy = ValueFunctionPolicy(model, "proposed")
        k = policy.choose(demo.state, c, hm, demo.goal_xy)
        assert 0 <= k < len(c), f"{change}: chose {k}"
