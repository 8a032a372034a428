"""Policies by name: nominal, ranking, lee2006, proposed, expert (DESIGN.md section 1)."""

from __future__ import annotations

from footdrake.errors import InputError

POLICY_NAMES = ("nominal", "ranking", "lee2006", "proposed", "expert")
LEARNED_POLICIES = ("ranking", "lee2006", "proposed")
"""The policies that read a model file."""


def make_policy(name: str, terrain, model_path: str | None, sim):
    """Builds the named policy.

    ``expert`` is the oracle demonstrator: it alone sees the true ``terrain``.  The learned
    policies load ``model_path`` (default: the bundled model).
    """
    if name == "nominal":
        from footdrake.planning.policy import NominalPolicy
        return NominalPolicy()
    if name == "expert":
        from footdrake.experts.oracle import OraclePolicy
        return OraclePolicy(terrain, sim.crawl, sim.candidates)
    if name in LEARNED_POLICIES:
        from footdrake.learning.model import default_model_path, load_model
        from footdrake.learning.policies import RankingPolicy, ValueFunctionPolicy
        path = model_path or default_model_path()
        model = load_model(path)
        if name == "ranking":
            return RankingPolicy(model)
        return ValueFunctionPolicy(model, variant=name)
    raise InputError("--policy", name, f"unknown policy; choose one of {', '.join(POLICY_NAMES)}")
