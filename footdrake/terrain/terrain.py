"""The true terrain: the plane z = 0 plus static axis-aligned boxes (DESIGN.md section 2)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Box:
    """A static axis-aligned box: centre and full size along x, y, z (metres, world frame)."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]

    @property
    def top(self) -> float:
        return self.center[2] + 0.5 * self.size[2]

    @property
    def lower_xy(self) -> np.ndarray:
        return np.array(self.center[:2]) - 0.5 * np.array(self.size[:2])

    @property
    def upper_xy(self) -> np.ndarray:
        return np.array(self.center[:2]) + 0.5 * np.array(self.size[:2])


@dataclass(frozen=True)
class Terrain:
    """A terrain: where the robot starts, where it walks to, and the boxes on the ground."""

    name: str
    start: tuple[float, float]
    goal: tuple[float, float]
    boxes: tuple[Box, ...] = ()
    description: str = ""
    extras: dict = field(default_factory=dict, compare=False, hash=False)

    def height_at(self, xy: np.ndarray) -> np.ndarray:
        """True terrain height at points ``xy`` (..., 2): the highest box top covering each
        point, else 0.  Vectorised over points and boxes."""
        xy = np.asarray(xy, dtype=float)
        flat = xy.reshape(-1, 2)
        h = np.zeros(flat.shape[0])
        if self.boxes:
            lo = np.array([b.lower_xy for b in self.boxes])  # (m, 2)
            hi = np.array([b.upper_xy for b in self.boxes])
            top = np.array([b.top for b in self.boxes])
            inside = np.all((flat[:, None, :] >= lo) & (flat[:, None, :] <= hi), axis=-1)
            h = np.max(np.where(inside, top, 0.0), axis=1, initial=0.0)
        return h.reshape(xy.shape[:-1])

    @property
    def direction(self) -> np.ndarray:
        """Unit vector from start to goal (the walking direction)."""
        d = np.asarray(self.goal, float) - np.asarray(self.start, float)
        n = np.linalg.norm(d)
        return d / n if n > 0 else np.array([1.0, 0.0])

    @property
    def length(self) -> float:
        """Distance from start to the goal line."""
        return float(np.linalg.norm(np.asarray(self.goal, float) - np.asarray(self.start, float)))

    def progress(self, xy: np.ndarray) -> np.ndarray:
        """Signed distance of points past the start, along start -> goal."""
        return (np.asarray(xy, float)[..., :2] - np.asarray(self.start, float)) @ self.direction

    def offside(self, xy: np.ndarray) -> np.ndarray:
        """Signed distance of points to the left of the line through start and goal."""
        d = self.direction
        r = np.asarray(xy, float)[..., :2] - np.asarray(self.start, float)
        return d[0] * r[..., 1] - d[1] * r[..., 0]

    def crossed_goal_line(self, xy: np.ndarray) -> bool:
        """Whether a point has crossed the line through ``goal`` perpendicular to start->goal."""
        return bool(self.progress(xy) >= self.length)

    def bounds_xy(self, margin: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned xy bounds covering start, goal and every box, plus a margin."""
        pts = [np.asarray(self.start, float), np.asarray(self.goal, float)]
        for b in self.boxes:
            pts += [b.lower_xy, b.upper_xy]
        pts = np.array(pts)
        return pts.min(axis=0) - margin, pts.max(axis=0) + margin
