"""Every learned part in one ``Model``, its file format, and the offline training pipeline.

Training (``train``), as the paper's Figure 1: demonstrations -> template library (every
reachable candidate of every demonstration, two scales) -> eq. 6 ranking learned by l1
logistic regression on pairwise differences, templates with zero weight dropped -> the
eq. 7 QP twice: for ``proposed`` (linear features plus the kept templates) and for
``lee2006`` (linear features only, the method of [2]).

Features, one definition for training and the policies:

- ranking features x(f) of a candidate foothold f (``ranking_features``): the linear
  features of the state F(s, f) it leads to (names prefixed ``next:``), the foothold's
  terrain features, and its similarity to every template.
- value features phi(s) (``value_features``): the linear features of s and, for
  ``proposed``, the similarity of the terrain at s's *last-placed foot*
  (StateBatch.p_WF_moved) to every kept template.  In F(s, f) the last-placed foot is f
  itself, so eq. 4 sees the templates of the candidate; for a demonstrated state s_i
  (a RobotState) it is the leg before s_i's swing leg in the crawl order.

File format ``footdrake-model/1`` (JSON), written atomically by ``save_model``::

    {"format": "footdrake-model/1",
     "gamma": 0.9,
     "configs": {"templates": {...}, "features": {...}, "reward": {...},
                 "crawl": {...}, "candidates": {...}, "perception": {...}},
     "templates": {"medium": {"heights": [[...], ...], "sources": [[demo, cand], ...]},
                   "large": {...}},
     "ranking": {"feature_names": [...], "weights": [...]},
     "value_functions": {"proposed": {"feature_names": [...], "theta": [...],
                                      "mean": [...], "scale": [...], "intercept": b,
                                      "delta": d},
                         "lee2006": {...}},
     "training": {...}}

``load_model`` checks every field (an InputError names the file and the field).
"""


import dataclasses
import math
import time
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from footdrake.errors import ConfigRangeError, InputError, check_choice, check_config, check_ranges
from footdrake.experts.dataset import Demonstration, DemoSet
from footdrake.gait.crawl import CrawlConfig, nominal_foothold_xy
from footdrake.io import (
    atomic_write_json,
    check_format,
    config_from_json,
    is_finite_json_number,
    load_json,
)
from footdrake.learning.features import (
    FOOTHOLD_FEATURE_NAMES,
    LINEAR_FEATURE_NAMES,
    FeatureConfig,
    foothold_features,
    linear_features,
)
from footdrake.learning.ranking import L1PairwiseRanker, pairwise_differences, prune_library
from footdrake.learning.templates import (
    SCALES,
    TemplateConfig,
    TemplateLibrary,
    build_library,
    extract_patches,
    template_features,
)
from footdrake.learning.value_function import SOLVERS as QP_SOLVERS
from footdrake.learning.value_function import Eq7ValueFunction, select_suboptimal
from footdrake.planning.candidates import CandidateConfig
from footdrake.planning.reward import RewardWeights, reward
from footdrake.planning.state import RobotState, StateBatch
from footdrake.planning.transition import transition
from footdrake.terrain.heightmap import HeightMap, PerceptionConfig
from footdrake.terrain.io import MAX_HEIGHT

MODEL_FORMAT = "footdrake-model/1"
VARIANTS: tuple[str, ...] = ("proposed", "lee2006")
NEXT_PREFIX = "next:"


# ----------------------------------------------------------------------------- features

def ranking_feature_names(templates: TemplateLibrary) -> list[str]:
    """Column names of ``ranking_features``."""
    return ([NEXT_PREFIX + n for n in LINEAR_FEATURE_NAMES] + list(FOOTHOLD_FEATURE_NAMES)
            + templates.names())


def value_feature_names(templates: TemplateLibrary | None) -> list[str]:
    """Column names of ``value_features`` (templates None: linear features only)."""
    return list(LINEAR_FEATURE_NAMES) + (templates.names() if templates is not None else [])


def ranking_features(next_states: StateBatch, p_WF: np.ndarray, p_nominal: np.ndarray,
                     goal_xy: np.ndarray, height_map: HeightMap, feature_cfg: FeatureConfig,
                     template_cfg: TemplateConfig, templates: TemplateLibrary) -> np.ndarray:
    """x(f) for candidates ``p_WF`` (n, 3) leading to ``next_states``: (n, d), columns as
    ranking_feature_names(templates)."""
    p = np.atleast_2d(np.asarray(p_WF, float))
    shared = (feature_cfg.medium_size == template_cfg.medium_size
              and feature_cfg.large_size == template_cfg.large_size
              and feature_cfg.samples == template_cfg.samples)
    patches = extract_patches(height_map, p, template_cfg) if shared else None
    parts = [linear_features(next_states, goal_xy, height_map),
             foothold_features(p, p_nominal, height_map, feature_cfg, patches)]
    if patches is None:
        parts.append(templates.features(height_map, p, template_cfg))
    else:
        parts += [template_features(patches[s], templates.templates[s], template_cfg.sigma)
                  for s in SCALES if len(templates.templates[s])]
    return np.concatenate(parts, -1)


def value_features(batch: StateBatch, goal_xy: np.ndarray, height_map: HeightMap,
                   template_cfg: TemplateConfig, templates: TemplateLibrary | None) -> np.ndarray:
    """phi(s) for each state of ``batch``: (n, k), columns as value_feature_names(templates).

    The templates are evaluated at each state's last-placed foot, ``batch.p_WF_moved``.
    """
    lin = linear_features(batch, goal_xy, height_map)
    if templates is None or len(templates) == 0:
        return lin
    return np.concatenate([lin, templates.features(height_map, batch.p_WF_moved, template_cfg)],
                          -1)


# ----------------------------------------------------------------------------- the model

@dataclass(frozen=True, eq=False)
class LinearValue:
    """A learned V(s) = theta . (phi(s) - mean) / scale + intercept (eq. 5 on standardised
    features; the intercept changes no decision, see value_function.py)."""

    feature_names: tuple[str, ...]
    theta: np.ndarray
    mean: np.ndarray
    scale: np.ndarray
    intercept: float = 0.0
    delta: float = 0.0
    """The eq. 7 margin reached in training."""

    def __post_init__(self):
        # Fold the standardisation into raw-unit weights once: V = phi . w + c.
        w = self.theta / self.scale
        object.__setattr__(self, "_w", w)
        object.__setattr__(self, "_c", float(self.intercept - self.mean @ w))

    def __call__(self, phi: np.ndarray) -> np.ndarray:
        """V for feature rows phi (n, k): (n,)."""
        return np.asarray(phi, float) @ self._w + self._c

    def tail_weights(self, k: int) -> np.ndarray:
        """The raw-unit weights of the features after the first ``k`` (a copy)."""
        return self._w[k:].copy()

    def from_parts(self, phi_head: np.ndarray, tail: np.ndarray) -> np.ndarray:
        """V from the first k features phi_head (n, k) and the rest's weighted sum ``tail``
        (n,) = phi_tail . tail_weights(k), computed elsewhere (the policies read it from a
        per-map layer): phi_head . w_head + tail + c."""
        phi_head = np.asarray(phi_head, float)
        return (phi_head @ self._w[:phi_head.shape[-1]] + self._c) + tail

    @staticmethod
    def from_estimator(est: Eq7ValueFunction, names) -> "LinearValue":
        return LinearValue(tuple(names), est.theta_.copy(), est.mean_.copy(), est.scale_.copy(),
                           float(est.intercept_), float(est.delta_))


@dataclass(frozen=True, eq=False)
class Model:
    """Every learned part of footdrake and the settings it was learned with.

    Attributes:
      templates: the kept templates (after l1 pruning), both scales.
      ranking_names, ranking_weights: W of eq. 6 over ranking_feature_names(templates),
        in raw feature units: R(f) = ranking_weights . x(f).
      values: "proposed" and "lee2006" -> LinearValue (eq. 5 learned by eq. 7).
      gamma: the discount factor of eq. 4 / eq. 7.
      template_config, feature_config, reward_weights: feature and reward settings.
      crawl, candidates, perception: the gait, candidate grid and perception the
        demonstrations were made with.
      info: training report (library sizes, QP sizes, timings), informational.
    """

    templates: TemplateLibrary
    ranking_names: tuple[str, ...]
    ranking_weights: np.ndarray
    values: dict[str, LinearValue]
    gamma: float
    template_config: TemplateConfig = field(default_factory=TemplateConfig)
    feature_config: FeatureConfig = field(default_factory=FeatureConfig)
    reward_weights: RewardWeights = field(default_factory=RewardWeights)
    crawl: CrawlConfig = field(default_factory=CrawlConfig)
    candidates: CandidateConfig = field(default_factory=CandidateConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    info: dict = field(default_factory=dict)


def default_model_path() -> Path:
    """footdrake/data/default_model.json, the bundled model (docs/learning.md: how it is made)."""
    return Path(str(resources.files("footdrake.data").joinpath("default_model.json")))


def default_demos_path() -> Path:
    """footdrake/data/default_demos.json, the demonstrations the bundled model is trained on."""
    return Path(str(resources.files("footdrake.data").joinpath("default_demos.json")))


_CONFIGS = {"templates": ("template_config", TemplateConfig),
            "features": ("feature_config", FeatureConfig),
            "reward": ("reward_weights", RewardWeights),
            "crawl": ("crawl", CrawlConfig),
            "candidates": ("candidates", CandidateConfig),
            "perception": ("perception", PerceptionConfig)}


def model_to_dict(model: Model) -> dict:
    """The JSON document of ``model`` (format footdrake-model/1)."""
    return {
        "format": MODEL_FORMAT,
        "gamma": float(model.gamma),
        "configs": {k: dataclasses.asdict(getattr(model, attr))
                    for k, (attr, _) in _CONFIGS.items()},
        "templates": {s: {"heights": model.templates.templates[s].tolist(),
                          "sources": model.templates.sources[s].tolist()} for s in SCALES},
        "ranking": {"feature_names": list(model.ranking_names),
                    "weights": np.asarray(model.ranking_weights, float).tolist()},
        "value_functions": {v: {"feature_names": list(f.feature_names), "theta": f.theta.tolist(),
                                "mean": f.mean.tolist(), "scale": f.scale.tolist(),
                                "intercept": float(f.intercept), "delta": float(f.delta)}
                            for v, f in model.values.items()},
        "training": _jsonable(model.info),
    }


def save_model(model: Model, path) -> None:
    """Writes ``model`` to ``path`` atomically (never a half-written file)."""
    atomic_write_json(path, model_to_dict(model))


def load_model(path) -> "Model":
    """Reads and validates a ``footdrake-model/1`` file; a bad file is an InputError naming
    the file and the offending field."""
    src = str(path)
    return model_from_dict(check_format(src, load_json(path), MODEL_FORMAT), src)


def model_from_dict(doc: dict, source: str = "model") -> "Model":
    """Builds a Model from its JSON document, validating every field."""
    _keys(doc, source, "", {"format", "gamma", "configs", "templates", "ranking",
                            "value_functions"}, {"training"})
    gamma = _number(doc["gamma"], source, "gamma")
    if not 0 <= gamma < 1:
        raise InputError(source, "gamma", f"must be in [0, 1), got {gamma}")
    configs = _obj(doc["configs"], source, "configs")
    _keys(configs, source, "configs.", set(), set(_CONFIGS))
    kw = {attr: config_from_json(cls, configs.get(name, {}), source, f"configs.{name}")
          for name, (attr, cls) in _CONFIGS.items()}
    tcfg: TemplateConfig = kw["template_config"]

    tdoc = _obj(doc["templates"], source, "templates")
    _keys(tdoc, source, "templates.", set(SCALES), set())
    temps, srcs = {}, {}
    for s in SCALES:
        sd = _obj(tdoc[s], source, f"templates.{s}")
        _keys(sd, source, f"templates.{s}.", {"heights", "sources"}, set())
        h = _bounded(_array(sd["heights"], source, f"templates.{s}.heights", ndim=2,
                            allow_empty=True), source, f"templates.{s}.heights", MAX_HEIGHT)
        if len(h) and h.shape[1] != tcfg.dim:
            raise InputError(source, f"templates.{s}.heights",
                             f"each template needs {tcfg.dim} heights "
                             f"({tcfg.samples} x {tcfg.samples}), got {h.shape[1]}")
        temps[s] = h.reshape(len(h), tcfg.dim)
        so = _array(sd["sources"], source, f"templates.{s}.sources", ndim=2, allow_empty=True)
        if len(so) != len(h) or (len(so) and so.shape[1] != 2):
            raise InputError(source, f"templates.{s}.sources",
                             f"expected {len(h)} [demonstration, candidate] pairs")
        if so.size and not ((so >= 0) & (so < MAX_MODEL_VALUE) & (so == np.round(so))).all():
            raise InputError(source, f"templates.{s}.sources",
                             "expected indices: whole numbers >= 0")
        srcs[s] = so.reshape(len(h), 2).astype(np.int64)
    library = TemplateLibrary(temps, srcs)

    rdoc = _obj(doc["ranking"], source, "ranking")
    _keys(rdoc, source, "ranking.", {"feature_names", "weights"}, set())
    names = _names(rdoc["feature_names"], source, "ranking.feature_names")
    expected = ranking_feature_names(library)
    if names != expected:
        raise InputError(source, "ranking.feature_names",
                         f"expected {len(expected)} names matching the kept templates "
                         f"({', '.join(expected[:3])}, ...), got {len(names)}")
    weights = _bounded(_array(rdoc["weights"], source, "ranking.weights", ndim=1,
                              length=len(names)), source, "ranking.weights")

    vdoc = _obj(doc["value_functions"], source, "value_functions")
    _keys(vdoc, source, "value_functions.", set(VARIANTS), set())
    values = {}
    for v in VARIANTS:
        f = f"value_functions.{v}"
        d = _obj(vdoc[v], source, f)
        _keys(d, source, f + ".", {"feature_names", "theta", "mean", "scale"},
              {"intercept", "delta"})
        vn = _names(d["feature_names"], source, f + ".feature_names")
        exp = value_feature_names(library if v == "proposed" else None)
        if vn != exp:
            raise InputError(source, f + ".feature_names", f"expected {len(exp)} names "
                             f"({', '.join(exp[:3])}, ...), got {len(vn)}")
        theta, mean, scale = (
            _bounded(_array(d[k], source, f"{f}.{k}", ndim=1, length=len(vn)), source,
                     f"{f}.{k}") for k in ("theta", "mean", "scale"))
        if not (scale >= 1e-9).all():
            raise InputError(source, f + ".scale", "every scale must be >= 1e-9")
        intercept, delta = (float(_bounded(_number(d.get(k, 0.0), source, f"{f}.{k}"), source,
                                           f"{f}.{k}")) for k in ("intercept", "delta"))
        values[v] = LinearValue(tuple(vn), theta, mean, scale, intercept, delta)

    info = doc.get("training", {})
    if not isinstance(info, dict):
        raise InputError(source, "training", "expected a JSON object")
    return Model(templates=library, ranking_names=tuple(names), ranking_weights=weights,
                 values=values, gamma=gamma, info=info, **kw)


MAX_MODEL_VALUE = 1e9
"""Largest magnitude of a model's weights, means, scales and intercepts: trained ones are
below 1e3; far larger ones overflow the scores to inf and NaN, and choose at random."""


def _bounded(a, source: str, fld: str, bound: float = MAX_MODEL_VALUE) -> np.ndarray:
    """``a`` (an array or a number) as an array, or an InputError when a value's magnitude
    exceeds ``bound``."""
    a = np.asarray(a)
    if a.size and np.abs(a).max() > bound:
        k = int(np.abs(a).ravel().argmax())
        raise InputError(source, fld, f"{float(a.ravel()[k])!r} exceeds {bound:g} in magnitude")
    return a


def _obj(v, source, fld) -> dict:
    if not isinstance(v, dict):
        raise InputError(source, fld, f"expected a JSON object, got {type(v).__name__}")
    return v


def _keys(d: dict, source: str, prefix: str, required: set, optional: set) -> None:
    for k in sorted(required):
        if k not in d:
            raise InputError(source, prefix + k, "missing")
    for k in d:
        if k not in required and k not in optional:
            raise InputError(source, prefix + str(k), "unknown key")


def _number(v, source, fld) -> float:
    if not is_finite_json_number(v):
        raise InputError(source, fld, f"expected a finite number, got {v!r}")
    return float(v)


def _names(v, source, fld) -> list[str]:
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise InputError(source, fld, "expected a list of strings")
    return list(v)


def _array(v, source, fld, ndim: int, length: int | None = None,
           allow_empty: bool = False) -> np.ndarray:
    if not isinstance(v, list):
        raise InputError(source, fld, f"expected a list, got {type(v).__name__}")
    if allow_empty and len(v) == 0:
        return np.zeros((0,) * ndim)
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise InputError(source, fld, "expected numbers in a rectangular array") from None
    except OverflowError:  # an integer too large for a float
        raise InputError(source, fld, "contains non-finite values") from None
    if a.ndim != ndim or (ndim == 1 and any(isinstance(x, bool) for x in v)):
        raise InputError(source, fld, f"expected a {ndim}-d array of numbers, got shape {a.shape}")
    if not np.isfinite(a).all():
        raise InputError(source, fld, "contains non-finite values")
    if length is not None and len(a) != length:
        raise InputError(source, fld, f"expected {length} values, got {len(a)}")
    return a


def _jsonable(obj):
    """Plain JSON types (numpy scalars/arrays converted, non-finite floats -> None)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


# ----------------------------------------------------------------------------- training

@dataclass
class TrainConfig:
    """Settings of the offline pipeline (loadable with yaml_load_typed)."""

    templates: TemplateConfig = field(default_factory=TemplateConfig)
    features: FeatureConfig = field(default_factory=FeatureConfig)
    reward: RewardWeights = field(default_factory=RewardWeights)
    ranking_C: float = 0.05
    """Inverse l1 strength of the eq. 6 logistic regression (smaller: fewer templates)."""
    gamma: float = 0.9
    alpha: float = 1e-3
    """Weight of ||theta||^2 in eq. 7 (on standardised features)."""
    beta: float = 1e-2
    """Weight of the squared Bellman residuals in eq. 7."""
    n_suboptimal: int = 3
    """Sub-optimal instances per demonstration in eq. 7 (section IV.B: three)."""
    seed: int = 0
    """Seed of the sub-optimal instances' selection (value_function.select_suboptimal)."""
    solver: str = "clarabel"
    """QP solver of eq. 7: "clarabel" or "osqp"."""

    def __post_init__(self):
        check_ranges(self, {"ranking_C": (0, None, "open"), "alpha": (0, None),
                            "beta": (0, None), "n_suboptimal": (1, None), "seed": (0, None)})
        if not 0 <= self.gamma < 1:
            raise ConfigRangeError("gamma", f"must be in [0, 1), got {self.gamma!r}")
        check_choice(self, "solver", QP_SOLVERS)


@dataclass(frozen=True, eq=False)
class _DemoContext:
    """What training needs of one demonstration, computed once."""

    height_map: HeightMap
    goal_xy: np.ndarray
    state: RobotState
    p_WF: np.ndarray
    reachable: np.ndarray
    chosen: int
    next_states: StateBatch
    p_nominal: np.ndarray
    rewards: np.ndarray


def _contexts(demoset: DemoSet, cfg: TrainConfig, source: str) -> list[_DemoContext]:
    maps: dict[tuple[int, int], HeightMap] = {}
    out = []
    for i, d in enumerate(demoset.demonstrations):
        _check_demo(d, i, source)
        key = (id(d.terrain), int(d.height_map_seed))
        if key not in maps:
            maps[key] = demoset.height_map(d)
        hm = maps[key]
        p = np.asarray(d.candidates_p_WF, float)
        nxt = transition(d.state, p, demoset.crawl)
        nom_xy = nominal_foothold_xy(d.state.p_WF, d.state.rpy_WB[2], d.state.swing_leg,
                                     demoset.crawl)
        nom = np.array([nom_xy[0], nom_xy[1], float(hm.height_at(nom_xy))])
        reach = np.asarray(d.reachable, bool)
        r = reward(d.state, p, nxt, reach, d.goal_xy, hm, demoset.crawl, cfg.reward)
        out.append(_DemoContext(hm, np.asarray(d.goal_xy, float), d.state, p, reach,
                                int(d.chosen), nxt, nom, r))
    return out


def _check_demo(d: Demonstration, i: int, source: str) -> None:
    p = np.asarray(d.candidates_p_WF)
    r = np.asarray(d.reachable)
    f = f"demonstrations[{i}]"
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2:
        raise InputError(source, f + ".candidates_p_WF", f"expected (n >= 2, 3), got {p.shape}")
    if r.shape != (len(p),):
        raise InputError(source, f + ".reachable", f"expected {len(p)} flags, got {r.shape}")
    if not 0 <= int(d.chosen) < len(p) or not bool(r[int(d.chosen)]):
        raise InputError(source, f + ".chosen", "must index a reachable candidate")


def train(demoset: DemoSet, config: TrainConfig | None = None,
          source: str = "demonstrations") -> "Model":
    """The offline pipeline: template library -> l1 ranking and pruning -> both eq. 7 QPs.

    ``source`` names the demonstrations in error messages (e.g. the file).  The returned
    Model's ``info`` holds the library size before/after pruning, the QP sizes, the
    solvers' times and the wall time of each stage.
    """
    cfg = config or TrainConfig()
    check_config(cfg)  # a TrainConfig read by yaml_load_typed skipped its checks
    if len(demoset) == 0:
        raise InputError(source, "demonstrations", "no demonstrations")
    t_start = time.perf_counter()
    ctx = _contexts(demoset, cfg, source)
    t_ctx = time.perf_counter()

    # Template library (section III.C): every reachable candidate, both scales.
    library = build_library([c.height_map for c in ctx], [c.p_WF for c in ctx],
                            [c.reachable for c in ctx], cfg.templates)
    t_lib = time.perf_counter()

    # Eq. 6 ranking on pairwise differences, on reachable candidates only.
    # The feature matrices are made one demonstration at a time as the differences are
    # taken (a generator): together they are as large as the differences themselves.
    reach = [np.flatnonzero(c.reachable) for c in ctx]
    n_fixed = len(LINEAR_FEATURE_NAMES) + len(FOOTHOLD_FEATURE_NAMES)
    _check_eq6_memory(sum(max(len(idx) - 1, 0) for idx in reach), n_fixed + len(library),
                      source)
    chosen = [int(np.searchsorted(idx, c.chosen)) for c, idx in zip(ctx, reach, strict=True)]
    feats = (ranking_features(c.next_states.take(idx), c.p_WF[idx], c.p_nominal, c.goal_xy,
                              c.height_map, cfg.features, cfg.templates, library)
             for c, idx in zip(ctx, reach, strict=True))
    X, y, _ = pairwise_differences(feats, chosen)
    if len(X) == 0:
        raise InputError(source, "demonstrations",
                         "no demonstration offers a reachable alternative to the expert's choice")
    # Scale columns so that the l1 penalty treats metres, radians and similarities alike;
    # W is stored in raw units (divided back).  The first half of X holds the differences
    # (y == 1).  X is scaled in place: LIBLINEAR makes its own copy, twice X's size.
    col_scale = X[:len(X) // 2].std(0)
    col_scale = np.where(col_scale > 1e-12, col_scale, 1.0)
    X /= col_scale
    ranker = L1PairwiseRanker(C=cfg.ranking_C, random_state=cfg.seed).fit(X, y)
    w_raw = ranker.coef_ / col_scale
    kept, lib_report = prune_library(library, w_raw[n_fixed:])
    keep_mask = np.abs(w_raw[n_fixed:]) > 0
    ranking_w = np.concatenate([w_raw[:n_fixed], w_raw[n_fixed:][keep_mask]])
    t_rank = time.perf_counter()

    # Eq. 7, once per variant, on the same demonstrations and sub-optimal instances.
    rng = np.random.default_rng(cfg.seed)
    subs = [select_suboptimal(c.reachable, c.chosen, cfg.n_suboptimal, rng) for c in ctx]
    values, qp_info, t_qp = {}, {}, {}
    for variant in VARIANTS:
        t0 = time.perf_counter()
        temps = kept if variant == "proposed" else None
        est = _fit_eq7(ctx, subs, temps, cfg)
        values[variant] = LinearValue.from_estimator(est, value_feature_names(temps))
        t_qp[variant] = time.perf_counter() - t0
        qp_info[variant] = {"variables": est.n_variables_, "constraints": est.n_constraints_,
                            "solver": est.solver_name_, "solve_time_s": est.solve_time_s_,
                            "delta": est.delta_, "objective": est.objective_}
    t_end = time.perf_counter()

    info = {
        "n_demonstrations": len(ctx),
        "library": lib_report,
        "ranking": {"C": cfg.ranking_C, "pairs": int(len(X) // 2), "features": int(X.shape[1]),
                    "nonzero_weights": int(ranker.support_.sum())},
        "qp": qp_info,
        "timings_s": {"prepare": t_ctx - t_start, "library": t_lib - t_ctx,
                      "ranking": t_rank - t_lib, "qp_proposed": t_qp["proposed"],
                      "qp_lee2006": t_qp["lee2006"], "total": t_end - t_start},
        "train_config": {"ranking_C": cfg.ranking_C, "gamma": cfg.gamma, "alpha": cfg.alpha,
                         "beta": cfg.beta, "n_suboptimal": cfg.n_suboptimal, "seed": cfg.seed,
                         "solver": cfg.solver},
    }
    return Model(templates=kept, ranking_names=tuple(ranking_feature_names(kept)),
                 ranking_weights=ranking_w, values=values, gamma=cfg.gamma,
                 template_config=cfg.templates, feature_config=cfg.features,
                 reward_weights=cfg.reward, crawl=demoset.crawl, candidates=demoset.candidates,
                 perception=demoset.perception, info=_jsonable(info))


def eq6_memory_bytes(pairs: int, features: int) -> int:
    """Peak memory of the eq. 6 fit [bytes]: the mirrored data set X (2 pairs x features
    doubles) and LIBLINEAR's two copies of it, by rows and by columns (16 bytes an entry).
    Measured: 14.1 GB at 9353 pairs x 18953 features (116 demonstrations), 14.2 estimated."""
    return 2 * pairs * features * (8 + 2 * 16)


def available_memory_bytes() -> int | None:
    """Memory the system can still give [bytes] (Linux: MemAvailable + SwapFree of
    /proc/meminfo), or None where that cannot be read."""
    try:
        fields = dict(line.split(":", 1) for line in
                      Path("/proc/meminfo").read_text().splitlines() if ":" in line)
        return sum(int(fields[k].split()[0]) * 1024 for k in ("MemAvailable", "SwapFree"))
    except (OSError, KeyError, ValueError):
        return None


def _check_eq6_memory(pairs: int, features: int, source: str) -> None:
    # Both sizes grow with the demonstrations, so memory grows with their square; past
    # what the machine has, the fit would be killed by the kernel minutes in, without a
    # word.  Refused before the data set is built.
    need, free = eq6_memory_bytes(pairs, features), available_memory_bytes()
    if free is not None and need > free:
        raise InputError(source, "demonstrations",
                         f"training would need about {need / 1e9:.1f} GB for the eq. 6 data set "
                         f"({pairs} pairs x {features} features), more than the "
                         f"{free / 1e9:.1f} GB this machine has free; use fewer demonstrations")


def fit_eq7(demoset: DemoSet, templates: TemplateLibrary | None,
            config: TrainConfig | None = None,
            source: str = "demonstrations") -> Eq7ValueFunction:
    """Eq. 7 alone on ``demoset`` with given templates (None: linear features only, the
    lee2006 variant), the sub-optimal instances drawn as train() draws them."""
    cfg = config or TrainConfig()
    ctx = _contexts(demoset, cfg, source)
    rng = np.random.default_rng(cfg.seed)
    subs = [select_suboptimal(c.reachable, c.chosen, cfg.n_suboptimal, rng) for c in ctx]
    return _fit_eq7(ctx, subs, templates, cfg)


def _fit_eq7(ctx: list[_DemoContext], subs: list[np.ndarray], templates: TemplateLibrary | None,
             cfg: TrainConfig) -> Eq7ValueFunction:
    """Assembles the eq. 7 data for one feature set and solves the QP."""
    J = max(1, max(len(s) for s in subs))
    m = len(ctx)
    phi_s, phi_star, r_star, r_sub, phi_sub, mask = [], [], [], [], [], []
    for c, sub in zip(ctx, subs, strict=True):
        idx = np.concatenate([[c.chosen], sub]).astype(int)
        phi_s.append(value_features(c.state.as_batch(), c.goal_xy, c.height_map,
                                    cfg.templates, templates)[0])
        phi_n = value_features(c.next_states.take(idx), c.goal_xy, c.height_map, cfg.templates,
                               templates)
        k = phi_n.shape[1]
        phi_star.append(phi_n[0])
        r_star.append(c.rewards[c.chosen])
        pad = J - len(sub)
        phi_sub.append(np.concatenate([phi_n[1:], np.zeros((pad, k))]))
        r_sub.append(np.concatenate([c.rewards[sub], np.zeros(pad)]))
        mask.append(np.arange(J) < len(sub))
    est = Eq7ValueFunction(alpha=cfg.alpha, beta=cfg.beta, gamma=cfg.gamma, solver=cfg.solver)
    return est.fit(np.array(phi_s), np.array(r_star), np.array(phi_star),
                   np.array(r_sub).reshape(m, J), np.array(phi_sub).reshape(m, J, -1),
                   np.array(mask).reshape(m, J))
