"""Weighted template similarities as a layer of the height map, computed once per map.

A policy never needs a foothold's template similarities k(P(f), T_j) (templates.py) one by
one, only their weighted sum w . k: the template part of V-hat(s) = theta . phi(s) (eq. 5),
or of the ranking W . x(f) (eq. 6).  And that sum depends on the foothold's cell alone:
the patches are aligned with the map's grid around the cell nearest f, and their heights
are taken relative to f's height, which for every candidate is the support height of that
cell (HeightMap.support_height, planning/candidates.py).

So ``TemplateScoreLayer.build`` evaluates w . k for a foothold resting on every cell of the
map, once per perceived map (when the planner is built), and a decision reads it at its
candidates' cells: one gather in place of the patch extraction and the (candidates x
templates) similarity product, the largest single cost of a ``proposed`` decision.
Elevation-mapping pipelines precompute their traversability layers the same way (grid_map's
filter chains).  A foothold off the grid, or not at its cell's support height, is not
covered: ``template_scores`` then computes its sum directly, so the two always agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from footdrake.learning.templates import TemplateConfig, TemplateLibrary
from footdrake.terrain.heightmap import HeightMap


@dataclass(frozen=True, eq=False)
class TemplateScoreLayer:
    """w . k(P(f), T) for a foothold f resting at each cell of one height map.

    Attributes:
      height_map: the map the layer belongs to.
      foot_z: (ny, nx) the foothold height each cell's score assumes (the support height).
      score: (ny, nx) the weighted template similarity sum at each cell.
    """

    height_map: HeightMap
    foot_z: np.ndarray
    score: np.ndarray

    @staticmethod
    def build(library: TemplateLibrary, height_map: HeightMap, cfg: TemplateConfig,
              weights: np.ndarray, foot_radius: float, chunk: int = 1024) -> TemplateScoreLayer:
        """The layer of ``library``'s similarities weighted by ``weights`` (len(library),),
        for feet of ``foot_radius`` (their support height).  Chunks of ``chunk`` cells keep
        the patches in cache (about 80 ms for a 3 x 1.6 m map at 1 cm on one core)."""
        w = np.asarray(weights, float)
        if w.shape != (len(library),):
            raise ValueError(f"{w.shape[0] if w.ndim else 0} weights for {len(library)} templates")
        foot_z = height_map.max_filtered(foot_radius).heights
        ny, nx = foot_z.shape
        iy, ix = np.divmod(np.arange(ny * nx), nx)
        score = np.empty(ny * nx)
        for a in range(0, ny * nx, chunk):
            sl = slice(a, a + chunk)
            xy = height_map.origin + np.stack([ix[sl], iy[sl]], -1) * height_map.resolution
            p = np.concatenate([xy, foot_z.ravel()[sl, None]], -1)
            score[sl] = library.features(height_map, p, cfg) @ w
        score = score.reshape(ny, nx)
        score.setflags(write=False)
        return TemplateScoreLayer(height_map, foot_z, score)

    def lookup(self, p_WF: np.ndarray) -> np.ndarray | None:
        """The scores at footholds p_WF (n, 3): (n,), or None when one of them is off the
        grid or not at its cell's support height (the layer does not cover it)."""
        ny, nx = self.score.shape
        c = self.height_map.cell_index(p_WF[:, :2])
        if not ((c >= 0).all() and (c[:, 0] < nx).all() and (c[:, 1] < ny).all()):
            return None
        flat = c[:, 1].astype(np.intp) * nx + c[:, 0].astype(np.intp)
        if not (self.foot_z.ravel()[flat] == p_WF[:, 2]).all():
            return None
        return self.score.ravel()[flat]


def template_scores(library: TemplateLibrary, height_map: HeightMap, p_WF: np.ndarray,
                    cfg: TemplateConfig, weights: np.ndarray,
                    layer: TemplateScoreLayer | None = None) -> np.ndarray:
    """w . k(P(f), T) for footholds p_WF (n, 3): (n,), read from ``layer`` when it belongs to
    ``height_map`` and covers them, else computed from the patches."""
    p = np.asarray(p_WF, float).reshape(-1, 3)
    if layer is not None and layer.height_map is height_map:
        s = layer.lookup(p)
        if s is not None:
            return s
    return library.features(height_map, p, cfg) @ np.asarray(weights, float)
