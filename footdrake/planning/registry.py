"""Policies by name: nominal, ranking, lee2006, proposed, expert (DESIGN.md section 1),
and your own, named by where their factory lives.

A policy name with a colon is a *plugin*: ``package.module:factory`` (an importable
module) or ``path/to/file.py:factory`` (a Python file).  ``factory`` is called with the
keyword arguments it accepts among ``model_path`` (the ``--model`` file, or None) and
``sim`` (the SimConfig), and returns a FootholdPolicy (planning/policy.py): an object
with ``choose(state, candidates, height_map, goal_xy) -> index`` and, optionally,
``prepare(height_map)``.  Like every policy but ``expert``, a plugin sees only the
perceived height map, never the true terrain.  ``walk --policy`` and ``evaluate
--policies`` take such names as they take the built-in ones (docs/policies.md).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import os
import re
import sys
from pathlib import Path

from footdrake.errors import InputError
from footdrake.io import file_sha256

POLICY_NAMES = ("nominal", "ranking", "lee2006", "proposed", "expert")
LEARNED_POLICIES = ("ranking", "lee2006", "proposed")
"""The policies that read a model file."""

PLUGIN_FORM = "MODULE:FACTORY or FILE.py:FACTORY"


def is_plugin(name: str) -> bool:
    """Whether ``name`` names a plugin policy (it has a colon) rather than a built-in one."""
    return ":" in str(name)


def check_policy(name: str, option: str = "--policy") -> None:
    """Fails with an InputError naming ``option`` unless ``name`` is a built-in policy or a
    plugin whose factory can be found (the module is imported)."""
    if is_plugin(name):
        plugin_factory(name, option)
    elif name not in POLICY_NAMES:
        raise InputError(option, str(name), f"unknown policy; choose one of "
                         f"{', '.join(POLICY_NAMES)}, or {PLUGIN_FORM}")


def _split(spec: str, option: str) -> tuple[str, str]:
    where, _, attr = str(spec).rpartition(":")
    if not where or not attr.isidentifier():
        raise InputError(option, spec, f"a plugin policy is {PLUGIN_FORM}")
    return where, attr


def plugin_error(spec: str, what: str, method: str = "choose") -> InputError:
    """The InputError for plugin ``spec``'s broken contract, ``what`` its ``method``
    (choose or scores) did (planning/policy.PolicyChoiceError): it names the plugin's file
    or module and its factory."""
    where, attr = _split(spec, "--policy")
    return InputError(where, f"{attr}: {method}()", what)


def plugin_source(spec: str, option: str = "--policy") -> Path | None:
    """The Python file a plugin's factory is loaded from (None if it has none)."""
    where, _ = _split(spec, option)
    if where.endswith(".py"):
        return Path(where)
    module = _import(where, spec, option)
    f = getattr(module, "__file__", None)
    return Path(f) if f else None


def plugin_factory(spec: str, option: str = "--policy"):
    """The callable a plugin policy name points to (see the module docstring)."""
    where, attr = _split(spec, option)
    module = _import(where, spec, option)
    factory = getattr(module, attr, None)
    if not callable(factory):
        raise InputError(option, spec, f"{where} has no callable {attr!r}")
    return factory


def _import(where: str, spec: str, option: str):
    if where.endswith(".py"):
        path = Path(where).resolve()
        if not path.is_file():
            raise InputError(option, spec, f"no such file {where}")
        # One module per file, under a name derived from its path: loading the same file
        # twice (the check, then the run) gives the same module.
        name = "footdrake_plugin_" + hashlib.sha256(str(path).encode()).hexdigest()[:16]
        if name in sys.modules:
            return sys.modules[name]
        loader_spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(loader_spec)
        sys.modules[name] = module
        try:
            loader_spec.loader.exec_module(module)
        except Exception as e:
            del sys.modules[name]
            raise InputError(option, spec, f"cannot load {where}: {type(e).__name__}: {e}") \
                from None
        return module
    try:
        return importlib.import_module(where)
    except Exception as e:
        raise InputError(option, spec, f"cannot import {where}: {type(e).__name__}: {e}") \
            from None


def policy_label(name: str) -> str:
    """The policy's name in file names: a built-in name as is; a plugin as the stem of its
    module or file and the factory, ``stem.factory``, with anything but letters, digits,
    '.', '-' and '_' replaced by '_'."""
    if not is_plugin(name):
        return str(name)
    where, attr = _split(name, "--policies")
    stem = Path(where).stem if where.endswith(".py") else where.rpartition(".")[2]
    return re.sub(r"[^A-Za-z0-9._-]", "_", f"{stem}.{attr}")


def make_policy(name: str, terrain, model_path: str | None, sim):
    """Builds the named policy.

    ``expert`` is the oracle demonstrator: it alone sees the true ``terrain``.  The learned
    policies load ``model_path`` (default: the bundled model).  A plugin's factory gets
    ``model_path`` and ``sim`` if it takes them.
    """
    if is_plugin(name):
        return _make_plugin(name, model_path, sim)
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
        return ValueFunctionPolicy(model, variant=name, crawl=sim.crawl)
    check_policy(name)
    raise AssertionError(name)


def _make_plugin(name: str, model_path: str | None, sim):
    factory = plugin_factory(name)
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):  # a builtin without a signature: call it bare
        params = {}
    takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    offered = {"model_path": model_path, "sim": sim}
    try:
        policy = factory(**{k: v for k, v in offered.items() if takes_any or k in params})
    except Exception as e:  # the plugin refused its inputs (a missing model file, ...)
        raise InputError("--policy", name, f"the factory raised {type(e).__name__}: {e}") \
            from None
    if not callable(getattr(policy, "choose", None)):
        raise InputError("--policy", name, f"the factory returned a {type(policy).__name__}, "
                         "which has no choose(state, candidates, height_map, goal_xy)")
    return policy


def policy_source_sha256(name: str) -> str | None:
    """SHA-256 of a plugin's source file (None for the built-in policies and for plugins
    without one): evaluate refuses to mix runs of an edited plugin with older ones."""
    if not is_plugin(name):
        return None
    path = plugin_source(name, "--policies")
    return file_sha256(path) if path is not None and os.path.isfile(path) else None
