"""Terrain geometry in a MultibodyPlant: the ground and every box, for contact and display."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box as BoxShape
from pydrake.geometry import GeometryId
from pydrake.math import RigidTransform
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant

from footdrake.terrain.terrain import Terrain

FRICTION = (1.0, 1.0)
"""Static and dynamic Coulomb friction of the terrain (the paper ignores slipping)."""
COLOUR_FULL_HEIGHT = 0.06
"""Box height [m] drawn in the darkest colour; the scale is shared by every terrain so the
same colour means the same height everywhere."""
GROUND_COLOUR = np.array([0.62, 0.66, 0.60, 1.0])
GROUND_COLLISION_MARGIN = 5.0
"""How far the ground's collision box reaches beyond the terrain's xy bounds [m]."""
GROUND_COLLISION_THICKNESS = 1.0
_GROUND_VISUAL_THICKNESS = 0.02
# Low -> high: sand, ochre, rust, dark brown.
_STOPS = np.array([[0.93, 0.86, 0.62], [0.90, 0.64, 0.25], [0.72, 0.33, 0.14],
                   [0.38, 0.16, 0.08]])


def height_colour(height: float) -> np.ndarray:
    """RGBA for a box of ``height``: a fixed sand -> dark brown ramp up to 6 cm."""
    t = float(np.clip(height / COLOUR_FULL_HEIGHT, 0.0, 1.0)) * (len(_STOPS) - 1)
    i = min(int(t), len(_STOPS) - 2)
    rgb = _STOPS[i] + (t - i) * (_STOPS[i + 1] - _STOPS[i])
    return np.append(rgb, 1.0)


def AddTerrain(plant: MultibodyPlant, terrain: Terrain,  # noqa: N802
               friction: float = FRICTION[0]) -> list[GeometryId]:
    """Registers the terrain on ``plant``'s world body, before ``Finalize()``.

    The ground is a large box whose top face is z = 0 (collision: 1 m thick, 5 m beyond the
    terrain on every side; visual: a thin slab 1 m beyond it); every terrain box is
    collision and visual geometry, coloured by its height.  ``friction`` is the Coulomb
    coefficient between the robot (whose geometries have 1) and the terrain: Drake
    combines two coefficients as 2 m1 m2 / (m1 + m2), so the terrain gets f / (2 - f).

    The ground is deliberately not a HalfSpace: FCL builds the anchored broadphase tree by
    sorting AABB centres, and a half-space's infinite AABB has NaN centres, which made
    ``CreateDefaultContext()`` segfault (memory-layout dependent) with terrain4's 157 boxes.

    Returns:
      The collision GeometryIds of the terrain: the ground first, then the boxes in the
      order of ``terrain.boxes``.  Contact results name these ids, which is how a contact
      monitor tells terrain from robot.
    """
    world = plant.world_body()
    mu = float(friction) / (2.0 - float(friction))  # the pair with the robot's 1 gives f
    friction = CoulombFriction(mu, mu)
    ids = [_register_ground(plant, terrain, GROUND_COLLISION_MARGIN, GROUND_COLLISION_THICKNESS,
                            "terrain_ground", friction=friction)]
    _register_ground(plant, terrain, 1.0, _GROUND_VISUAL_THICKNESS, "terrain_ground_visual",
                     colour=GROUND_COLOUR)
    for i, b in enumerate(terrain.boxes):
        X = RigidTransform(np.asarray(b.center, float))
        shape = BoxShape(*b.size)
        ids.append(plant.RegisterCollisionGeometry(world, X, shape, f"terrain_box_{i}", friction))
        plant.RegisterVisualGeometry(world, X, shape, f"terrain_box_{i}_visual",
                                     height_colour(b.top))
    return ids


def _register_ground(plant: MultibodyPlant, terrain: Terrain, margin: float, thickness: float,
                     name: str, friction=None, colour=None) -> GeometryId:
    lo, hi = terrain.bounds_xy(margin=margin)
    size, centre = hi - lo, 0.5 * (lo + hi)
    X = RigidTransform([centre[0], centre[1], -0.5 * thickness])
    shape = BoxShape(size[0], size[1], thickness)
    if friction is not None:
        return plant.RegisterCollisionGeometry(plant.world_body(), X, shape, name, friction)
    return plant.RegisterVisualGeometry(plant.world_body(), X, shape, name, colour)
