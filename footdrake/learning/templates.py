"""Terrain templates (section III.C, after Kalakrishnan et al. [3]).

A *terrain template* is a discretised height map of a small square area around a
foothold, with heights taken relative to the foothold's own height (so a template
describes the terrain's shape, not its altitude).  The paper drops Kalakrishnan's
smallest scale (it encodes friction and slip, which its simulation ignores) and uses two:
``medium`` and ``large`` (``TemplateConfig``: by default 6 cm and 12 cm squares, 7 x 7
samples each, so 1 cm and 2 cm spacing).

The *library* is the set of patches at every reachable candidate foothold of every
demonstration, including the expert's choice, at both scales (``build_library``).

The feature value of template T for a foothold with patch P (same scale, both flattened
to s*s heights) is the Gaussian similarity

    k(P, T) = exp(-||P - T||^2 / (s*s * sigma^2)),

i.e. exp(-(mean squared height difference) / sigma^2): 1 for an identical shape, about
exp(-1) when the two differ by sigma (1 cm by default) per sample on average, and ~0 for
unrelated shapes.  ``template_features`` evaluates it for all patches x templates at once.
"""


from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from footdrake.errors import check_ranges
from footdrake.terrain.heightmap import HeightMap

SCALES: tuple[str, ...] = ("medium", "large")


@dataclass
class TemplateConfig:
    """Template scales, sampling and similarity width."""

    medium_size: float = 0.06
    """Side of the medium-scale square [m]."""
    large_size: float = 0.12
    """Side of the large-scale square [m]."""
    samples: int = 7
    """Samples per side at each scale: a template has samples * samples heights."""
    sigma: float = 0.01
    """Similarity width [m]: the RMS height difference at which k(P, T) = exp(-1)."""

    def __post_init__(self):
        check_ranges(self, {"medium_size": (0, 1, "open"), "large_size": (0, 1, "open"),
                            "samples": (1, 50), "sigma": (0, 1, "open")})

    @property
    def sizes(self) -> dict[str, float]:
        """Side length [m] of each scale, keyed by SCALES."""
        return {"medium": self.medium_size, "large": self.large_size}

    @property
    def dim(self) -> int:
        """Heights per template."""
        return self.samples * self.samples


def extract_patches(height_map: HeightMap, p_WF: np.ndarray, cfg: TemplateConfig,
                    scales: Sequence[str] = SCALES) -> dict[str, np.ndarray]:
    """Height patches around footholds ``p_WF`` (n, 3), relative to each foothold's height
    ``p_WF[:, 2]``: scale -> (n, samples * samples), rows along y, columns along x."""
    p = np.atleast_2d(np.asarray(p_WF, float))
    scales = list(scales)
    H = height_map.patches(p[:, :2], [cfg.sizes[s] for s in scales], cfg.samples)
    H = H.reshape(len(p), len(scales), -1) - p[:, 2:3, None]
    return {s: H[:, i] for i, s in enumerate(scales)}


def template_features(patches: np.ndarray, templates: np.ndarray,
                      sigma: float = TemplateConfig.sigma) -> np.ndarray:
    """Similarities k(P, T) (see the module docstring) of patches (n, d) to templates (t, d):
    (n, t), vectorised."""
    P = np.asarray(patches, float)
    T = np.asarray(templates, float)
    d = P.shape[-1]
    if T.shape[0] == 0:
        return np.zeros((P.shape[0], 0))
    sq = (P * P).sum(-1)[:, None] + (T * T).sum(-1)[None, :] - 2.0 * (P @ T.T)
    return np.exp(-np.maximum(sq, 0.0) / (d * sigma * sigma))


@dataclass(frozen=True, eq=False)
class TemplateLibrary:
    """Templates per scale and where each came from.

    Attributes:
      templates: scale -> (t_scale, samples * samples) heights relative to the foothold.
      sources: scale -> (t_scale, 2) int, (demonstration index, candidate index) of the
        foothold each template was extracted at (-1, -1 when unknown).
    """

    templates: dict[str, np.ndarray]
    sources: dict[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        unknown = set(self.templates) - set(SCALES)
        if unknown:
            raise ValueError(f"unknown template scales {sorted(unknown)}; expected {SCALES}")
        t = {s: np.array(self.templates.get(s, np.zeros((0, 0))), float) for s in SCALES}
        src = {s: np.array(self.sources.get(s, np.full((len(t[s]), 2), -1)), np.int64)
               for s in SCALES}
        for s in SCALES:
            if t[s].ndim != 2 or src[s].shape != (len(t[s]), 2):
                raise ValueError(f"{s} templates {t[s].shape} / sources {src[s].shape} mismatch")
        # Own copies, so that a frozen library never shares arrays with its caller.
        object.__setattr__(self, "templates", t)
        object.__setattr__(self, "sources", src)

    def counts(self) -> dict[str, int]:
        """Number of templates per scale."""
        return {s: int(len(self.templates[s])) for s in SCALES}

    def __len__(self) -> int:
        return sum(self.counts().values())

    def names(self) -> list[str]:
        """Feature names, ``"<scale>:<index>"``, in the order of ``features`` columns."""
        return [f"{s}:{i}" for s in SCALES for i in range(len(self.templates[s]))]

    def features(self, height_map: HeightMap, p_WF: np.ndarray, cfg: TemplateConfig) -> np.ndarray:
        """(n, len(self)) similarity of the patches at footholds p_WF (n, 3) to every
        template, scales in SCALES order."""
        n = np.atleast_2d(p_WF).shape[0]
        used = [s for s in SCALES if len(self.templates[s])]
        if not used:
            return np.zeros((n, 0))
        patches = extract_patches(height_map, p_WF, cfg, used)
        if len(used) == 1:
            return template_features(patches[used[0]], self.templates[used[0]], cfg.sigma)
        # Both scales in one product: the templates as a block matrix (each row zero outside
        # its own scale's columns), so ||P - T||^2 = |P_scale|^2 + |T|^2 - 2 P . T_block.
        T, onehot, T_sq = self._blocks
        P = np.concatenate([patches[s] for s in used], -1)
        P_sq = (P * P).reshape(len(P), len(used), -1).sum(-1)
        sq = P_sq @ onehot + T_sq - 2.0 * (P @ T.T)
        return np.exp(-np.maximum(sq, 0.0) / (cfg.dim * cfg.sigma * cfg.sigma))

    @cached_property
    def _blocks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The used scales' templates as one block matrix (t, scales * d), which scale each
        template belongs to (scales, t) and the templates' squared norms (t,)."""
        used = [s for s in SCALES if len(self.templates[s])]
        d = self.templates[used[0]].shape[1]
        t = len(self)
        T = np.zeros((t, len(used) * d))
        onehot = np.zeros((len(used), t))
        row = 0
        for i, s in enumerate(used):
            k = len(self.templates[s])
            T[row:row + k, i * d:(i + 1) * d] = self.templates[s]
            onehot[i, row:row + k] = 1.0
            row += k
        return T, onehot, (T * T).sum(-1)

    def subset(self, keep: np.ndarray) -> "TemplateLibrary":
        """The library restricted to ``keep`` (bool, len(self)), in ``names`` order."""
        keep = np.asarray(keep, bool)
        if keep.shape != (len(self),):
            raise ValueError(f"keep mask has shape {keep.shape}, library has {len(self)}")
        out_t, out_s, start = {}, {}, 0
        for s in SCALES:
            t = len(self.templates[s])
            k = keep[start:start + t]
            out_t[s] = self.templates[s][k]
            out_s[s] = self.sources[s][k]
            start += t
        return TemplateLibrary(out_t, out_s)


def build_library(height_maps: Sequence[HeightMap], candidates_p_WF: Sequence[np.ndarray],
                  reachable: Sequence[np.ndarray], cfg: TemplateConfig) -> "TemplateLibrary":
    """The template library of section III.C: the patches at every reachable candidate of
    every demonstration (the expert's choice included), at both scales.

    The three sequences are indexed by demonstration; ``candidates_p_WF[i]`` is (n_i, 3)
    and ``reachable[i]`` (n_i,) bool.
    """
    per_scale = {s: [] for s in SCALES}
    src = []
    for i, (hm, p, r) in enumerate(zip(height_maps, candidates_p_WF, reachable, strict=True)):
        idx = np.flatnonzero(np.asarray(r, bool))
        if idx.size == 0:
            continue
        patches = extract_patches(hm, np.asarray(p, float)[idx], cfg)
        for s in SCALES:
            per_scale[s].append(patches[s])
        src.append(np.stack([np.full(idx.size, i), idx], -1))
    d = cfg.dim
    sources = np.concatenate(src).astype(np.int64) if src else np.zeros((0, 2), np.int64)
    templates = {s: np.concatenate(per_scale[s]) if per_scale[s] else np.zeros((0, d))
                 for s in SCALES}
    return TemplateLibrary(templates, {s: sources.copy() for s in SCALES})
