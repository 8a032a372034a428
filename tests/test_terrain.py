"""Terrain files, height grids, built-in terrains and the ``footdrake terrain`` command."""

from __future__ import annotations

import base64
import copy
import dataclasses
import json
import re
import subprocess
import sys

import numpy as np
import pytest

from footdrake.errors import InputError
from footdrake.terrain.builtin import (
    MAX_NEIGHBOUR_STEP,
    TEST_NAMES,
    TRAINING_FAMILY_TERRAINS,
    TRAINING_KINDS,
    builtin_names,
    generate_training_terrain,
    get_builtin,
    max_neighbour_step,
    resolve_terrain,
    training_terrain_names,
)
from footdrake.terrain.families import FAMILY_KINDS
from footdrake.terrain.io import (
    EXTRAS_HEIGHTMAP,
    heightmap_to_boxes,
    load_terrain,
    save_terrain,
    terrain_from_dict,
    terrain_to_dict,
)
from footdrake.terrain.terrain import Box


def _doc(**changes) -> dict:
    d = {
        "format": "footdrake-terrain/1",
        "name": "two boxes",
        "description": "a low slab and a tall block on it",
        "start": [0.0, 0.0],
        "goal": [2.1, 0.0],
        "boxes": [
            {"center": [0.5, 0.0, 0.01], "size": [0.2, 1.0, 0.02]},
            {"center": [0.55, 0.1, 0.025], "size": [0.1, 0.1, 0.05]},
        ],
    }
    d.update(changes)
    return d


def _cli(*args, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "footdrake", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


# --- parsing and heights -------------------------------------------------------------------

def test_parse_and_heights_have_known_answers():
    t = terrain_from_dict(_doc(), "mem.json")
    assert t.name == "two boxes" and t.start == (0.0, 0.0) and t.goal == (2.1, 0.0)
    assert len(t.boxes) == 2 and t.boxes[1] == Box((0.55, 0.1, 0.025), (0.1, 0.1, 0.05))
    pts = np.array([[0.0, 0.0], [0.45, -0.4], [0.55, 0.1], [0.52, 0.07], [0.59, 0.0],
                    [0.5, 0.6], [1.0, 0.0]])
    expected = [0.0, 0.02, 0.05, 0.05, 0.02, 0.0, 0.0]
    np.testing.assert_allclose(t.height_at(pts), expected, atol=1e-12,
                               err_msg="height = highest box top covering the point, else 0")
    assert t.length == pytest.approx(2.1)


def test_progress_and_offside_are_along_and_left_of_the_start_goal_line():
    t = dataclasses.replace(terrain_from_dict(_doc(), "mem.json"), start=(1.0, 1.0),
                            goal=(1.0, 3.0))  # walking +y: left is -x
    pts = np.array([[1.0, 2.0], [0.5, 1.0], [1.5, 4.0]])
    np.testing.assert_allclose(t.progress(pts), [1.0, 0.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(t.offside(pts), [0.0, 0.5, -0.5], atol=1e-12,
                               err_msg="offside: signed distance to the left of start -> goal")


def test_boxes_may_be_empty_and_description_is_optional():
    d = _doc(boxes=[])
    del d["description"]
    t = terrain_from_dict(d, "x")
    assert t.boxes == () and t.description == ""
    assert float(t.height_at(np.array([0.3, 0.2]))) == 0.0


def test_save_load_round_trip(tmp_path):
    d = _doc(heightmap={"origin": [1.0, -0.1], "resolution": 0.1,
                        "heights": [[0.0, 0.02, 0.02], [0.01, 0.01, 0.0]]})
    t = terrain_from_dict(d, "mem")
    path = tmp_path / "t.json"
    save_terrain(t, path)
    back = load_terrain(path)
    assert back == t, "save then load must give the same terrain"
    assert back.extras[EXTRAS_HEIGHTMAP] == d["heightmap"], "the grid must survive saving"
    on_disk = json.loads(path.read_text())
    assert on_disk == d, "the file must hold the explicit boxes plus the grid, not grid boxes"
    assert not [p for p in tmp_path.iterdir() if p.name != "t.json"], "temporary files left"


def test_edited_terrain_saves_all_boxes_without_the_stale_grid(tmp_path):
    t = get_builtin("terrain3")
    edited = dataclasses.replace(t, boxes=t.boxes[1:])  # extras (the grid) carried along
    d = terrain_to_dict(edited)
    assert "heightmap" not in d and len(d["boxes"]) == len(t.boxes) - 1
    save_terrain(edited, tmp_path / "e.json")
    assert load_terrain(tmp_path / "e.json") == edited


# --- height grid -> boxes ------------------------------------------------------------------

def test_heightmap_cells_become_boxes_merged_along_x():
    heights = [[0.0, 0.02, 0.02, 0.03],
               [0.01, 0.01, 0.0, 0.01]]
    boxes = heightmap_to_boxes((1.0, 2.0), 0.1, np.array(heights))
    want = [((1.15, 2.0, 0.01), (0.2, 0.1, 0.02)),
            ((1.3, 2.0, 0.015), (0.1, 0.1, 0.03)),
            ((1.05, 2.1, 0.005), (0.2, 0.1, 0.01)),
            ((1.3, 2.1, 0.005), (0.1, 0.1, 0.01))]
    assert len(boxes) == len(want), f"expected 4 merged boxes, got {boxes}"
    for b, (c, s) in zip(boxes, want, strict=True):
        np.testing.assert_allclose(b.center, c, atol=1e-12, err_msg=f"centre of {b}")
        np.testing.assert_allclose(b.size, s, atol=1e-12, err_msg=f"size of {b}")
    # Heights at every cell centre equal the grid (cells of height 0 stay ground).
    t = terrain_from_dict(_doc(boxes=[], heightmap={"origin": [1.0, 2.0], "resolution": 0.1,
                                                    "heights": heights}), "mem")
    ix, iy = np.meshgrid(np.arange(4), np.arange(2))
    centres = np.stack([1.0 + 0.1 * ix, 2.0 + 0.1 * iy], axis=-1)
    np.testing.assert_allclose(t.height_at(centres), heights, atol=1e-12)
    np.testing.assert_allclose(t.height_at(centres + 0.04), heights, atol=1e-12,
                               err_msg="a cell is r x r around its centre")


def test_heightmap_boxes_follow_explicit_boxes():
    t = terrain_from_dict(_doc(heightmap={"origin": [3.0, 0.0], "resolution": 0.05,
                                          "heights": [[0.04, 0.04, 0.04]]}), "mem")
    assert len(t.boxes) == 3, "two explicit boxes, then one merged run of three cells"
    assert t.boxes[2].size == pytest.approx((0.15, 0.05, 0.04))
    assert float(t.height_at(np.array([3.05, 0.0]))) == pytest.approx(0.04)


# --- malformed files -----------------------------------------------------------------------

def _with(path: tuple, value):
    d = _doc(heightmap={"origin": [1.0, 0.0], "resolution": 0.1, "heights": [[0.01, 0.0]]})
    node = d
    for k in path[:-1]:
        node = node[k]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


_DELETE = object()
MALFORMED = [
    (("format",), "footdrake-terrain/2", "format"),
    (("format",), _DELETE, "format"),
    (("colour",), "red", "colour"),
    (("name",), _DELETE, "name"),
    (("name",), "", "name"),
    (("start",), _DELETE, "start"),
    (("goal",), _DELETE, "goal"),
    (("boxes",), _DELETE, "boxes"),
    (("boxes",), {"center": [0, 0, 0]}, "boxes"),
    (("description",), 3, "description"),
    (("start",), [0.0], "start"),
    (("start",), [0.0, float("nan")], "start"),
    (("goal",), [float("inf"), 0.0], "goal"),
    (("goal",), [0.0, 0.0], "goal"),  # equals start
    (("goal",), [True, 0.0], "goal"),
    (("boxes", 1, "size"), [0.1, 0.0, 0.05], "boxes[1].size"),
    (("boxes", 1, "size"), [0.1, -0.1, 0.05], "boxes[1].size"),
    (("boxes", 1, "size"), [0.1, 0.1], "boxes[1].size"),
    (("boxes", 0, "center"), [0.5, "0", 0.01], "boxes[0].center"),
    (("boxes", 0, "center"), [0.5, float("nan"), 0.01], "boxes[0].center"),
    (("boxes", 0, "center"), _DELETE, "boxes[0].center"),
    (("boxes", 1, "colour"), "red", "boxes[1].colour"),
    (("boxes", 1), [0.5, 0.0], "boxes[1]"),
    (("heightmap",), [1, 2], "heightmap"),
    (("heightmap", "scale"), 2, "heightmap.scale"),
    (("heightmap", "origin"), _DELETE, "heightmap.origin"),
    (("heightmap", "origin"), [1.0, float("inf")], "heightmap.origin"),
    (("heightmap", "resolution"), 0.0, "heightmap.resolution"),
    (("heightmap", "resolution"), float("nan"), "heightmap.resolution"),
    (("heightmap", "heights"), [], "heightmap.heights"),
    (("heightmap", "heights"), [[0.01, 0.0], [0.02]], "heightmap.heights[1]"),
    (("heightmap", "heights"), [[0.01, 0.0], 0.02], "heightmap.heights[1]"),
    (("heightmap", "heights"), [[0.01, -0.01]], "heightmap.heights[0][1]"),
    (("heightmap", "heights"), [[0.01, float("nan")]], "heightmap.heights[0][1]"),
    (("heightmap", "heights"), [[0.01, None]], "heightmap.heights[0][1]"),
    # Too large to perceive: the field that reaches farthest from the start is named.
    (("goal",), [1000.0, 0.0], "goal"),
    (("goal",), [10**400, 0.0], "goal"),  # an integer too large for a float
    (("boxes", 1, "size"), [1e9, 1e9, 0.05], "boxes[1].size"),
    (("boxes", 0, "center"), [0.5, -200.0, 0.01], "boxes[0].center"),
    (("heightmap", "resolution"), 20.0, "heightmap"),  # a 20 m x 20 m cell: 400 m^2
    # Taller than MAX_HEIGHT: the size when it alone is too tall, else the centre.
    (("boxes", 1, "size"), [0.1, 0.1, 1e308], "boxes[1].size"),
    (("boxes", 1, "center"), [0.55, 0.1, 50.0], "boxes[1].center"),
    (("heightmap", "heights"), [[0.01, 11.0]], "heightmap.heights[0][1]"),
    (("heightmap", "resolution"), 1e308, "heightmap.resolution"),
    (("heightmap", "origin"), [1e300, 0.0], "heightmap.origin"),
]


@pytest.mark.parametrize(("path", "value", "field"), MALFORMED,
                         ids=[f"{'.'.join(map(str, p))}={v!r}"[:60] for p, v, _ in MALFORMED])
def test_malformed_documents_name_the_field(path, value, field):
    d = _with(path, value)
    with pytest.raises(InputError) as err:
        terrain_from_dict(d, "bad.json")
    assert err.value.source == "bad.json"
    assert err.value.field == field, f"{path}={value!r}: named {err.value.field!r}: {err.value}"


def test_terrain_extent_limits_hold_at_their_bounds():
    # The perceived map (start, goal and boxes, widened by MAP_MARGIN on each side) may
    # cover MAX_AREA.  A long, narrow course fits; its width grown a little does not.
    from footdrake.terrain.heightmap import MAP_MARGIN
    from footdrake.terrain.io import MAX_AREA

    doc = _doc()
    doc["boxes"] = []
    m = 2 * MAP_MARGIN
    long = MAX_AREA / m - m  # a map of exactly MAX_AREA for a course along x
    for goal, ok in (([long - 0.01, 0.0], True), ([long + 0.01, 0.0], False),
                     ([14.0, 14.0], True), ([16.0, 16.0], False)):
        doc["goal"] = goal
        if ok:
            terrain_from_dict(doc, "ok.json")
            continue
        with pytest.raises(InputError) as err:
            terrain_from_dict(doc, "big.json")
        assert err.value.field == "goal", f"goal {goal}: named {err.value.field!r}"
        assert f"over {MAX_AREA:g} m^2" in err.value.message, err.value.message


def test_the_valid_base_document_parses():
    # Guards the malformed cases above: each must fail only because of its one change.
    terrain_from_dict(_with(("name",), "ok"), "ok.json")


@pytest.mark.parametrize(("text", "field"), [("[1, 2]", "(top level)"), ("{", "line 1"),
                                             ("[" + "9" * 5000 + "]", "file")])
def test_unreadable_files_are_input_errors(tmp_path, text, field):
    p = tmp_path / "t.json"
    p.write_text(text)
    with pytest.raises(InputError) as err:
        load_terrain(p)
    assert err.value.source == str(p) and err.value.field == field


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError) as err:
        resolve_terrain(str(tmp_path / "nope.json"))
    assert err.value.field == "file"


# --- built-in terrains ---------------------------------------------------------------------

def test_builtin_names_resolve_and_are_unique():
    names = builtin_names()
    assert len(set(names)) == len(names)
    assert names[:9] == ["flat", "terrain1", "terrain2", "terrain3", "terrain4",
                         "rough1", "rough2", "rough3", "rough4"]
    assert len(training_terrain_names()) == 12 + len(TRAINING_FAMILY_TERRAINS)
    assert set(training_terrain_names()) <= set(names)
    for n in names:
        t = resolve_terrain(n)
        assert t.name == n and t == get_builtin(n)
    with pytest.raises(InputError) as err:
        resolve_terrain("terrain5")
    assert err.value.source == "--terrain" and "terrain1" in err.value.message
    assert get_builtin("flat").boxes == () and get_builtin("flat").goal == (2.0, 0.0)


# The step-like built-ins: flat, the paper's four and the training families up to 6 cm (the
# rough set and the height-knob families are checked in tests/test_families.py).
STEP_LIKE = [n for n in builtin_names()
             if n == "flat" or n in TEST_NAMES or re.match(r"^train_[a-z]+_\d+$", n)]


@pytest.mark.parametrize("name", STEP_LIKE)
def test_builtin_terrains_are_walkable_layouts(name):
    t = get_builtin(name)
    assert t.start == (0.0, 0.0) and t.length == pytest.approx(2.0, abs=0.1)
    # Flat ground around the standing robot (feet at x in [-0.16, 0.16], y = +-0.1).
    x, y = np.meshgrid(np.linspace(-0.35, 0.35, 71), np.linspace(-0.45, 0.45, 91))
    assert np.all(t.height_at(np.stack([x, y], -1)) == 0.0), f"{name}: start area not flat"
    for b in t.boxes:
        assert b.lower_xy[0] >= 0.35 - 1e-9 and b.upper_xy[0] <= 2.0, f"{name}: {b} x range"
        assert b.lower_xy[1] >= -0.5 and b.upper_xy[1] <= 0.5, f"{name}: {b} y range"
        assert 0 < b.top <= 0.06 + 1e-9, f"{name}: {b} height"
    step = max_neighbour_step(t)
    assert step <= MAX_NEIGHBOUR_STEP + 1e-9, f"{name}: a {step * 100:.1f} cm step"


def test_test_terrains_get_harder():
    tops = [max(b.top for b in get_builtin(n).boxes) for n in TEST_NAMES]
    assert tops == sorted(tops) and tops[0] <= 0.02 and 0.05 <= tops[3] <= 0.06, tops
    x, y = np.meshgrid(np.arange(0.4, 1.9, 0.01), np.arange(-0.4, 0.4, 0.01))
    pts = np.stack([x, y], -1)
    mean_h = [float(get_builtin(n).height_at(pts).mean()) for n in TEST_NAMES]
    assert mean_h == sorted(mean_h), f"mean height should rise with difficulty: {mean_h}"


def test_training_terrains_never_reproduce_test_terrains():
    x, y = np.meshgrid(np.arange(0.3, 2.0, 0.01), np.arange(-0.45, 0.45, 0.01))
    pts = np.stack([x, y], -1)
    tests = {n: get_builtin(n) for n in TEST_NAMES}
    test_maps = {n: t.height_at(pts) for n, t in tests.items()}
    for name in training_terrain_names():
        tr = get_builtin(name)
        assert tr.boxes, f"{name} has no obstacles"
        h = tr.height_at(pts)
        for n, t in tests.items():
            assert set(tr.boxes) != set(t.boxes), f"{name} has the boxes of {n}"
            shared = len(set(tr.boxes) & set(t.boxes))
            assert shared <= 1, f"{name} shares {shared} boxes with {n}"
            differ = np.mean(np.abs(h - test_maps[n]) > 1e-6)
            assert differ > 0.2, f"{name} matches {n} at {1 - differ:.0%} of points"


def test_training_heights_cover_the_test_range():
    tops = [max(b.top for b in get_builtin(n).boxes) for n in training_terrain_names()]
    assert max(tops) >= 0.055 and min(tops) <= 0.035, tops
    kinds = {n.split("_")[1] for n in training_terrain_names()}
    assert kinds == set(TRAINING_KINDS) | set(FAMILY_KINDS)


@pytest.mark.parametrize("kind", TRAINING_KINDS)
def test_training_generator_is_deterministic_per_seed(kind):
    a, b = generate_training_terrain(7, kind), generate_training_terrain(7, kind)
    assert a == b and a.name == f"train_{kind}_7"
    assert terrain_to_dict(a) == terrain_to_dict(b)
    assert generate_training_terrain(8, kind) != a, "another seed must give another terrain"
    assert max_neighbour_step(a) <= MAX_NEIGHBOUR_STEP + 1e-9


def test_training_generator_rejects_unknown_kind():
    with pytest.raises(InputError):
        generate_training_terrain(0, "lava")


def test_builtin_terrain_files_round_trip(tmp_path):
    for n in builtin_names():
        save_terrain(get_builtin(n), tmp_path / f"{n}.json")
        assert load_terrain(tmp_path / f"{n}.json") == get_builtin(n), n


def test_builtin_results_are_independent_copies():
    t = get_builtin("terrain4")
    t.extras[EXTRAS_HEIGHTMAP]["heights"][0][0] = 1.0
    assert get_builtin("terrain4").extras[EXTRAS_HEIGHTMAP]["heights"][0][0] != 1.0


# --- plant geometry ------------------------------------------------------------------------

def test_add_terrain_registers_collision_geometry_with_friction():
    from pydrake.geometry import Role
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from footdrake.terrain.scene import AddTerrain

    t = get_builtin("terrain2")
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.002)
    ids = AddTerrain(plant, t)
    plant.Finalize()
    assert len(ids) == len(t.boxes) + 1 and len(set(ids)) == len(ids)
    inspector = scene_graph.model_inspector()
    for gid in ids:
        props = inspector.GetProximityProperties(gid)
        friction = props.GetProperty("material", "coulomb_friction")
        assert friction.static_friction() == 1.0 and friction.dynamic_friction() == 1.0
    n_visual = len(inspector.GetGeometries(inspector.world_frame_id(), Role.kIllustration))
    assert n_visual == len(t.boxes) + 1, "every box and the ground must be drawn"
    # No HalfSpace: its infinite AABB breaks FCL's broadphase build (see scene.py).
    assert {type(inspector.GetShape(g)).__name__ for g in ids} == {"Box"}
    ground = inspector.GetShape(ids[0])
    top = inspector.GetPoseInFrame(ids[0]).translation()[2] + ground.height() / 2
    assert top == pytest.approx(0.0, abs=1e-12), "the ground's top face must be z = 0"
    lo, hi = t.bounds_xy(margin=0.0)
    assert ground.width() >= hi[0] - lo[0] + 2 and ground.height() >= 0.5


# --- command line --------------------------------------------------------------------------

def test_cli_export_then_load_equals_builtin(tmp_path):
    out = tmp_path / "f.json"
    r = _cli("terrain", "export", "terrain1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert load_terrain(out) == get_builtin("terrain1")
    r = _cli("terrain", "export", "train_bars_1", "--out", str(tmp_path / "g.json"))
    assert r.returncode == 0 and load_terrain(tmp_path / "g.json") == get_builtin("train_bars_1")


def test_cli_generate_writes_new_terrains_of_the_training_families(tmp_path):
    # Seeds 0-2 are the built-in training terrains; any other seed is a new one, the same
    # file every time.
    r = _cli("terrain", "generate", "bars", "--seed", "1", "--out", str(tmp_path / "b1.json"))
    assert r.returncode == 0, r.stderr
    assert load_terrain(tmp_path / "b1.json") == get_builtin("train_bars_1")
    for k in (0, 1):
        r = _cli("terrain", "generate", "stepfield", "--seed", "17",
                 "--out", str(tmp_path / f"s{k}.json"))
        assert r.returncode == 0 and "train_stepfield_17" in r.stdout, r.stdout + r.stderr
    assert (tmp_path / "s0.json").read_bytes() == (tmp_path / "s1.json").read_bytes(), \
        "the same seed must give the same file"
    new = load_terrain(tmp_path / "s0.json")
    assert new.boxes != get_builtin("train_stepfield_0").boxes and max_neighbour_step(new) \
        <= MAX_NEIGHBOUR_STEP + 1e-9, "seed 17 is a new step field, within the families' 4 cm steps"
    for bad in (["nope"], ["bars", "--seed", "-1"]):
        r = _cli("terrain", "generate", *bad, "--out", str(tmp_path / "x.json"))
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert not (tmp_path / "x.json").exists(), "a refused command writes nothing"
    help_text = _cli("terrain", "generate", "--help").stdout
    assert all(kind in help_text for kind in TRAINING_KINDS), \
        f"the help must name every training family {TRAINING_KINDS}: {help_text}"


def test_cli_list_has_one_line_per_builtin():
    r = _cli("terrain", "list")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert [ln.split()[0] for ln in lines] == builtin_names()
    kinds = {ln.split()[0]: ln.split()[1] for ln in lines}
    assert kinds["flat"] == "flat" and kinds["terrain3"] == "test"
    assert kinds[training_terrain_names()[0]] == "train"
    assert re.search(r"terrain4 .*6\.0 cm.* 157 boxes", r.stdout), r.stdout


def test_cli_show_bad_file_fails_in_one_line(tmp_path):
    d = _doc()
    d["boxes"][1]["size"] = [0.1, -0.1, 0.05]
    (tmp_path / "bad.json").write_text(json.dumps(d))
    r = _cli("terrain", "show", "bad.json", "--html", "x.html", cwd=tmp_path)
    assert r.returncode == 2, r
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("footdrake: error: bad.json: boxes[1].size: "), lines[0]
    assert "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"], "left output behind"


def test_cli_show_unknown_name_fails_in_one_line(tmp_path):
    r = _cli("terrain", "show", "nosuch", "--html", "x.html", cwd=tmp_path)
    assert r.returncode == 2 and r.stderr.startswith("footdrake: error: ")
    assert "nosuch" in r.stderr and len(r.stderr.splitlines()) == 1
    assert not list(tmp_path.iterdir())


def test_cli_show_writes_self_contained_html(tmp_path):
    out = tmp_path / "t.html"
    r = _cli("terrain", "show", "terrain2", "--html", str(out))
    assert r.returncode == 0, r.stderr
    html = out.read_text()
    assert len(html) > 1_000_000, f"only {len(html)} bytes"
    assert not re.search(r"<script[^>]*\bsrc\s*=\s*[\"']?https?:", html), "external script"
    # Meshcat embeds its scene as base64 msgpack commands: decode them to find the boxes.
    scene = b"".join(base64.b64decode(m)
                     for m in re.findall(r"base64,([A-Za-z0-9+/=]+)", html))
    n_boxes = len(get_builtin("terrain2").boxes)
    assert f"terrain_box_{n_boxes - 1}_visual".encode() in scene, "terrain boxes missing"
    assert b"/quadruped/body" in scene, "the robot is missing"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.html"]


def test_standing_pose_puts_feet_on_the_ground():
    from footdrake.robot.model import (
        ALL_LEGS,
        leg_forward_kinematics,
        legs_inverse_kinematics,
        p_BH,
    )
    from footdrake.sim.config import SimConfig
    from footdrake.sim.diagram import standing_pose

    pose = standing_pose(get_builtin("terrain1"), np.zeros(2), 0.0, SimConfig())
    q = pose.q_joints.reshape(4, 3)
    assert pose.rpy_WB[2] == 0.0 and pose.p_WB[2] == pytest.approx(0.105)
    feet_z = pose.p_WB[2] + (p_BH + leg_forward_kinematics(q, ALL_LEGS))[:, 2]
    np.testing.assert_allclose(feet_z, 0.01, atol=1e-9, err_msg="foot spheres rest on z = 0")
    _, ok = legs_inverse_kinematics(p_BH + leg_forward_kinematics(q, ALL_LEGS))
    assert ok.all(), "the standing pose must respect Table 1's limits"


def test_deepcopy_of_document_is_not_mutated():
    d = _doc(heightmap={"origin": [1.0, 0.0], "resolution": 0.1, "heights": [[0.01]]})
    before = copy.deepcopy(d)
    t = terrain_from_dict(d, "mem")
    t.extras[EXTRAS_HEIGHTMAP]["resolution"] = 7
    assert d == before, "parsing must neither change nor alias the caller's document"


# ----------------------------------------------------------------------------- height map queries

def _random_map(seed=0):
    from footdrake.terrain.heightmap import HeightMap

    rng = np.random.default_rng(seed)
    return HeightMap(np.array([-0.3, -0.2]), 0.01, rng.uniform(0.0, 0.05, (40, 60))), rng


def test_grid_aligned_patches_equal_per_sample_lookups():
    # Away from cell-boundary ties, the aligned gather (1 and 2 cm spacing on the 1 cm map)
    # and the per-sample look-up give the same heights, also where the patch leaves the map
    # (zeros outside); a spacing that is not whole cells falls back to look-ups.
    from footdrake.terrain.heightmap import patch_offsets

    hm, rng = _random_map()
    centers = rng.uniform([-0.35, -0.25], [0.35, 0.25], (50, 2))
    for size in (0.06, 0.12, 0.05):
        want = hm.height_at(centers[:, None, None, :] + patch_offsets(size, 7))
        assert np.array_equal(hm.patch(centers, size, 7), want), f"{size} m patch differs"
    both = hm.patches(centers, (0.06, 0.12), 7)
    assert both.shape == (50, 2, 7, 7)
    assert np.array_equal(both[:, 1], hm.patch(centers, 0.12, 7)), "multi-size patch differs"


def test_support_height_and_swing_corridor_are_max_filters():
    hm, rng = _random_map(1)
    ny, nx = hm.heights.shape
    X, Y = np.meshgrid(hm.origin[0] + 0.01 * np.arange(nx), hm.origin[1] + 0.01 * np.arange(ny))
    cells = np.stack([X.ravel(), Y.ravel()], -1)
    h = hm.heights.ravel()
    for p in rng.uniform([-0.25, -0.15], [0.25, 0.15], (20, 2)):
        c = hm.origin + 0.01 * np.rint((p - hm.origin) / 0.01)  # the nearest cell's centre
        near = np.linalg.norm(cells - c, axis=-1) <= 0.01 + 1e-9
        assert hm.support_height(p, 0.01) == pytest.approx(h[near].max()), \
            "support height is not the highest cell within the foot radius"
    a, b = np.array([-0.1, 0.0]), np.array([0.1, 0.05])
    top = hm.max_along_segments(a, b, 0.02)
    s = np.linspace(0, 1, 16)[:, None]
    samples = hm.origin + 0.01 * np.rint((a + s * (b - a) - hm.origin) / 0.01)
    d = np.linalg.norm(cells[:, None, :] - samples[None], axis=-1).min(-1)
    assert top == pytest.approx(h[d <= 0.02 + 1e-9].max()), \
        "the swing corridor is not the highest cell within 2 cm of the sampled path"


def test_cli_output_into_a_closed_pipe_ends_without_a_traceback():
    # `footdrake terrain list | head -1`: the reader leaves after one line.
    proc = subprocess.Popen([sys.executable, "-m", "footdrake", "terrain", "list"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, bufsize=0)
    proc.stdout.read(1)
    proc.stdout.close()
    err = proc.stderr.read().decode()
    proc.wait(timeout=60)
    assert "Traceback" not in err, f"a closed pipe produced a traceback:\n{err}"


# --- the start stance on flat ground (terrain/start.py) --------------------------------------

def _with_box(center, size, start=(0.0, 0.0), goal=(2.0, 0.0)):
    return _doc(start=list(start), goal=list(goal),
                boxes=[{"center": list(center), "size": list(size)}])


@pytest.mark.parametrize("center, size", [
    ((-0.1, 0.05, 0.165), (0.1, 0.1, 0.33)),   # a tall box under the hind feet
    ((0.17, 0.0, 0.035), (0.05, 0.6, 0.07)),   # a step under the front feet
    ((0.0, 0.14, 0.01), (0.5, 0.04, 0.02)),    # a low bar beside the body, within 4 cm
])
def test_a_start_not_on_flat_ground_is_refused_naming_start(center, size):
    with pytest.raises(InputError) as err:
        terrain_from_dict(_with_box(center, size), "t.json")
    assert (err.value.source, err.value.field) == ("t.json", "start"), err.value
    assert "flat" in err.value.message


def test_a_start_on_a_platform_or_clear_of_boxes_is_accepted():
    # A platform under the whole stance is flat ground; a box 5 cm beyond the region is fine.
    terrain_from_dict(_with_box((0.0, 0.0, 0.075), (1.0, 1.0, 0.15)), "t.json")
    terrain_from_dict(_with_box((0.24, 0.0, 0.03), (0.04, 0.6, 0.06)), "t.json")
    # The region turns with the walking direction: a box ahead along +x is beside a robot
    # that walks toward +y.
    terrain_from_dict(_with_box((0.0, 0.17, 0.03), (0.6, 0.04, 0.06), goal=(2.0, 0.0)),
                      "t.json")
    with pytest.raises(InputError):
        terrain_from_dict(_with_box((0.0, 0.17, 0.03), (0.6, 0.04, 0.06), goal=(0.0, 2.0)),
                          "t.json")


def test_cli_refuses_a_start_in_a_box(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(_with_box((-0.1, 0.05, 0.165), (0.1, 0.1, 0.33))))
    r = _cli("walk", "--terrain", str(path), "--json", str(tmp_path / "w.json"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert f"{path}: start: " in r.stderr and not (tmp_path / "w.json").exists(), r.stderr
