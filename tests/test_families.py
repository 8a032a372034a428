"""The height-knob terrain families, the rough test set and ``terrain generate --height``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from footdrake.errors import InputError
from footdrake.experts.collect import TEST_TERRAIN_NAMES
from footdrake.experts.io import load_demos
from footdrake.learning.model import default_demos_path
from footdrake.terrain.builtin import (
    ROUGH_NAMES,
    TRAINING_FAMILY_TERRAINS,
    builtin_kind,
    generate_terrain,
    get_builtin,
    max_neighbour_step,
    training_terrain_names,
)
from footdrake.terrain.families import (
    FAMILY_HALF_WIDTH,
    FAMILY_KINDS,
    LADDER_SEED_BASE,
    MAX_FAMILY_HEIGHT,
    TRAINING_HALF_WIDTH,
    X_FIRST,
    generate_family_terrain,
)
from footdrake.terrain.io import load_terrain, terrain_to_dict


def _top(terrain) -> float:
    return max(b.top for b in terrain.boxes)


@pytest.mark.parametrize("kind", FAMILY_KINDS)
@pytest.mark.parametrize("height", [0.02, 0.055, 0.08, 0.13])
def test_each_kind_has_its_highest_top_at_the_height(kind, height):
    for seed in (LADDER_SEED_BASE, LADDER_SEED_BASE + 7):
        t = generate_family_terrain(kind, height, seed)
        assert _top(t) == pytest.approx(height, abs=1e-4), \
            f"{t.name}: highest top {_top(t):.4f} m, asked for {height} m"
        # Flat around the standing robot, obstacles within the families' band.
        x, y = np.meshgrid(np.linspace(-0.35, X_FIRST - 0.01, 40), np.linspace(-0.5, 0.5, 41))
        assert np.all(t.height_at(np.stack([x, y], -1)) == 0.0), f"{t.name}: start not flat"
        assert all(b.lower_xy[0] >= X_FIRST - 1e-9 and b.upper_xy[0] <= 1.4 + 1e-9
                   for b in t.boxes), f"{t.name}: a box outside x in [0.4, 1.4]"
        assert t.goal[0] > max(b.upper_xy[0] for b in t.boxes), f"{t.name}: goal on a box"


@pytest.mark.parametrize("kind", FAMILY_KINDS)
def test_the_same_seed_gives_the_same_terrain_and_another_another(kind):
    a = generate_family_terrain(kind, 0.06, 1003)
    b = generate_family_terrain(kind, 0.06, 1003)
    assert a == b and terrain_to_dict(a) == terrain_to_dict(b)
    assert generate_family_terrain(kind, 0.06, 1004).boxes != a.boxes, "seed must matter"


def test_the_kinds_are_what_they_say():
    mesa = generate_family_terrain("mesa", 0.08, 1000)
    assert len(mesa.boxes) == 1 and mesa.boxes[0].size[1] >= 1.0, "one slab across the width"
    stairs = generate_family_terrain("stairs", 0.08, 1000)
    assert [round(b.top, 4) for b in stairs.boxes] == [0.04, 0.08, 0.04], "risers of H/2"
    gaps = generate_family_terrain("gaps", 0.06, 1000)
    assert len(gaps.boxes) >= 2 and all(b.top == pytest.approx(0.06) for b in gaps.boxes)
    xs = sorted((b.lower_xy[0], b.upper_xy[0]) for b in gaps.boxes)
    assert all(x1 < x0 for (_, x1), (x0, _) in zip(xs, xs[1:], strict=False)), "gaps between"
    stones = generate_family_terrain("stones", 0.06, 1000)
    assert len(stones.boxes) > 20 and all(0.9 * 0.06 - 1e-3 <= b.top <= 0.06 + 1e-9
                                          for b in stones.boxes)
    rocks = generate_family_terrain("rocks", 0.06, 1000)
    assert all(0.4 * 0.06 - 1e-3 <= b.top <= 0.06 + 1e-9 for b in rocks.boxes)
    field = generate_family_terrain("stepfield", 0.06, 1000)
    assert "heightmap" in terrain_to_dict(field), "a step field is written as a grid"


@pytest.mark.parametrize("kind", FAMILY_KINDS)
def test_the_ladders_terrains_span_too_wide_to_walk_round(kind):
    """Robots walked round 1 m wide mesas, 0.65-1.2 m off the centre line, instead of
    climbing them (docs/findings.md); the ladder's terrains span FAMILY_HALF_WIDTH."""
    t = generate_family_terrain(kind, 0.06, LADDER_SEED_BASE + 2)
    x, y = np.meshgrid(np.linspace(X_FIRST + 0.01, 1.34, 60), np.linspace(-1.35, 1.35, 55))
    h = t.height_at(np.stack([x, y], -1))
    for side, rows in (("left", y[:, 0] > 1.0), ("right", y[:, 0] < -1.0)):
        assert (h[rows] > 0.02).any(axis=0).mean() > 0.3 and h[rows].max() > 0.03, \
            f"{t.name}: no obstacle 1.0-1.35 m to the {side} of the centre line"
    assert FAMILY_HALF_WIDTH >= 1.5, "the way round the end must turn 1.2 rad or more"


@pytest.mark.parametrize("kind", FAMILY_KINDS)
def test_the_inner_layout_is_the_same_at_every_width(kind):
    narrow = generate_family_terrain(kind, 0.06, LADDER_SEED_BASE + 4,
                                     half_width=TRAINING_HALF_WIDTH)
    wide = generate_family_terrain(kind, 0.06, LADDER_SEED_BASE + 4)
    # Off the cells' edges (a sample on one reads either side, within rounding).
    x, y = np.meshgrid(np.linspace(-0.3, 1.6, 191) + 1.3e-3, np.linspace(-0.4, 0.4, 81) + 1.7e-3)
    xy = np.stack([x, y], -1)
    np.testing.assert_array_equal(
        wide.height_at(xy), narrow.height_at(xy),
        err_msg=f"{kind}: the wider terrain changed the layout within 0.4 m of the centre")


def test_the_training_families_keep_their_1m_width():
    """The bundled demonstrations and model were made on them."""
    t = get_builtin("train_mesa_7cm_1")
    assert t.boxes[0].size[1] == pytest.approx(2 * TRAINING_HALF_WIDTH)


@pytest.mark.parametrize("bad", [0.0, -0.02, MAX_FAMILY_HEIGHT + 0.001, float("nan"), "x"])
def test_heights_out_of_range_are_refused(bad):
    with pytest.raises(InputError) as err:
        generate_family_terrain("mesa", bad, 1000)
    assert err.value.source == "--height"


def test_generate_terrain_dispatches_between_families_and_training_kinds():
    assert generate_terrain("stairs", None, 1) == get_builtin("train_stairs_1")
    assert generate_terrain("stairs", 0.05, 1) == generate_family_terrain("stairs", 0.05, 1)
    for kind, height, source in (("mesa", None, "--height"), ("blocks", 0.05, "--height"),
                                 ("lava", 0.05, "kind"), ("lava", None, "kind")):
        with pytest.raises(InputError) as err:
            generate_terrain(kind, height, 0)
        assert err.value.source == source, (kind, height, err.value)


def test_cli_generate_with_a_height(run_cli, tmp_path):
    for k in (0, 1):
        r = run_cli("terrain", "generate", "stones", "--height", "0.07", "--seed", "1002",
                    "--out", tmp_path / f"s{k}.json")
        assert r.returncode == 0 and "stones_7cm_s1002" in r.stdout, r.stdout + r.stderr
    assert (tmp_path / "s0.json").read_bytes() == (tmp_path / "s1.json").read_bytes()
    assert _top(load_terrain(tmp_path / "s0.json")) == pytest.approx(0.07)
    for bad in (["mesa", "--height", "0.5"], ["mesa", "--height", "0"], ["mesa"],
                ["bars", "--height", "0.05"]):
        r = run_cli("terrain", "generate", *bad, "--out", tmp_path / "x.json")
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, \
            f"{bad}: {r.stderr}"
        assert not (tmp_path / "x.json").exists(), "a refused command writes nothing"
    help_text = run_cli("terrain", "generate", "--help").stdout
    assert all(kind in help_text for kind in FAMILY_KINDS), help_text


# --- the rough test set and the training families --------------------------------------------

def test_rough_terrains_are_fixed_5_to_8_cm_and_mix_kinds():
    tops = [_top(get_builtin(n)) for n in ROUGH_NAMES]
    assert tops == sorted(tops) and tops[0] == pytest.approx(0.05) \
        and tops[-1] == pytest.approx(0.08), tops
    for n in ROUGH_NAMES:
        t = get_builtin(n)
        assert builtin_kind(n) == "rough" and t.start == (0.0, 0.0) and t.length == 2.0
        assert max_neighbour_step(t) >= 0.05 - 1e-9, f"{n}: no step of 5 cm or more"
        assert len({(round(b.size[0], 3), round(b.top, 3)) for b in t.boxes}) >= 2, \
            f"{n}: a single obstacle shape"
    # Literal data: the layout of rough4 as it is (a changed test terrain changes results).
    assert json.dumps(terrain_to_dict(get_builtin("rough4")), sort_keys=True).count(
        '"center"') == 22


def test_rough_terrains_are_never_demonstration_terrains():
    assert set(ROUGH_NAMES) <= set(TEST_TERRAIN_NAMES)
    assert not set(ROUGH_NAMES) & set(training_terrain_names())
    demos = load_demos(default_demos_path())
    names = {d.terrain.name for d in demos.demonstrations}
    assert not names & set(TEST_TERRAIN_NAMES), f"the bundled demonstrations use {names}"


def test_training_families_reach_10_cm_on_seeds_the_ladder_never_uses():
    heights = {h for _, h, _ in TRAINING_FAMILY_TERRAINS}
    assert max(heights) == pytest.approx(0.10)
    assert {k for k, _, _ in TRAINING_FAMILY_TERRAINS} == set(FAMILY_KINDS)
    assert all(s < LADDER_SEED_BASE for _, _, s in TRAINING_FAMILY_TERRAINS)
    for kind, height, _ in TRAINING_FAMILY_TERRAINS:
        name = f"train_{kind}_{round(height * 100)}cm_"
        assert any(n.startswith(name) for n in training_terrain_names()), name
