"""Atomic file writes, JSON reads that report bad files as InputError, file hashes, and
config dataclasses read from JSON objects and YAML files."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from footdrake.errors import ConfigRangeError, InputError


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Writes ``data`` to ``path`` via a temporary file in the same folder, then renames.

    A crash or a failed command never leaves a half-written file behind.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        # mkstemp creates 0600; give the file the permissions a plain open() would.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Writes text atomically (see atomic_write_bytes)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike, obj: Any) -> None:
    """Writes JSON atomically, indented, with a trailing newline."""
    atomic_write_text(path, json.dumps(obj, indent=2, allow_nan=False) + "\n")


def check_output_file(option: str, path: str | os.PathLike | None) -> None:
    """InputError unless ``path`` (an output file given by ``option``) can be written: it
    must not be a folder, and its folder must exist and be writable.  Commands check their
    outputs before they start work, not after."""
    if path is None:
        return
    path = Path(path)
    parent = path.resolve().parent
    if path.is_dir():
        raise InputError(option, str(path), "is a directory; give a file name")
    if not parent.is_dir():
        raise InputError(option, str(path), f"folder {parent} does not exist")
    _probe(option, path, parent)


def check_output_dir(option: str, path: str | os.PathLike | None) -> None:
    """InputError unless ``path`` (an output folder given by ``option``, made if missing)
    can hold files: it is a writable folder, or the nearest existing folder above it is."""
    if path is None:
        return
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(option, str(path), "exists and is not a folder")
    existing = path.resolve()
    while not existing.exists():
        existing = existing.parent
    if not existing.is_dir():
        raise InputError(option, str(path), f"{existing} is not a folder")
    _probe(option, path, existing)


def _probe(option: str, path: Path, folder: Path) -> None:
    """InputError unless a file can be made in ``folder``: tried with a temporary file,
    removed at once (permission bits do not tell for root, or on a read-only mount)."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        raise InputError(option, str(path),
                         f"folder {folder} is not writable: {e.strerror or e}") from None


@contextlib.contextmanager
def reported_as(option: str, path: str | os.PathLike):
    """An output that cannot be written after all (a full disk, a race) is reported as bad
    input naming ``option`` and ``path`` (one line, exit 2), not as a crash."""
    try:
        yield
    except OSError as e:
        raise InputError(option, str(path), f"cannot write: {e.strerror or e}") from None


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def load_json(path: str | os.PathLike) -> Any:
    """Reads a JSON file; a missing or unparsable file is an InputError naming it."""
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError:
        raise InputError(str(path), "file", "no such file") from None
    except IsADirectoryError:
        raise InputError(str(path), "file", "is a directory") from None
    except UnicodeDecodeError:
        raise InputError(str(path), "file", "not UTF-8 text") from None
    except json.JSONDecodeError as e:
        raise InputError(str(path), f"line {e.lineno}", f"invalid JSON: {e.msg}") from None
    except ValueError as e:  # an integer of more digits than Python converts (4300)
        raise InputError(str(path), "file", f"invalid JSON: {e}") from None


def is_json_number(v: Any) -> bool:
    """Whether a parsed JSON value is a number (an int or a float, not true or false:
    JSON booleans arrive as bool, a subclass of int)."""
    return isinstance(v, int | float) and not isinstance(v, bool)


def is_finite_json_number(v: Any) -> bool:
    """is_json_number, and finite as a float: not NaN or infinity, nor an integer too large
    for a float (converting one raises OverflowError)."""
    if not is_json_number(v):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def is_json_int(v: Any) -> bool:
    """Whether a parsed JSON value is an integer (not true or false)."""
    return isinstance(v, int) and not isinstance(v, bool)


def describe_json_value(v: Any) -> str:
    """A short description of a JSON value for error messages ("a list of length 3")."""
    if isinstance(v, bool):
        return f"boolean {str(v).lower()}"
    if v is None:
        return "null"
    if isinstance(v, list):
        return f"a list of length {len(v)}"
    if isinstance(v, dict):
        return "an object"
    if isinstance(v, str):
        return f"string {v!r}"
    return repr(v)


def check_format(source: str, obj: Any, expected: str) -> dict:
    """Checks that a loaded JSON document is an object carrying the expected format tag."""
    if not isinstance(obj, dict):
        raise InputError(source, "(top level)", "expected a JSON object")
    fmt = obj.get("format")
    if fmt != expected:
        raise InputError(source, "format", f"expected {expected!r}, got {fmt!r}")
    return obj


def config_from_json(cls, obj: Any, source: str, field: str, *, numbers_as_text: bool = False):
    """A config dataclass ``cls`` from a JSON object (the ``field`` of file ``source``; ""
    for a whole file).

    Unknown keys are errors and missing keys take the dataclass's defaults; each value must
    have its default's type (a bool, an integer, a string, a finite number for a float
    field, a list of finite numbers for a list field, an object for a nested config such
    as a SimConfig's sections).  With
    ``numbers_as_text`` a float field also takes text that reads as a number, as Drake's
    ``yaml_load_typed`` does (YAML 1.1 reads ``1e-3`` as text).  The dataclass's own range
    checks (errors.check_ranges) then run.  Every problem is an InputError naming the file
    and the full field, e.g. ``configs.reward.fall_margin``.
    """
    if not isinstance(obj, dict):
        raise InputError(source, field or "(top level)",
                         f"expected an object, got {describe_json_value(obj)}")
    defaults = cls()
    names = [f.name for f in dataclasses.fields(cls)]
    kwargs = {}
    for key, v in obj.items():
        where = f"{field}.{key}" if field else str(key)
        if key not in names:
            raise InputError(source, where, f"unknown key (allowed: {', '.join(names)})")
        default = getattr(defaults, key)
        if dataclasses.is_dataclass(default):
            kwargs[key] = config_from_json(type(default), v, source, where,
                                           numbers_as_text=numbers_as_text)
            continue
        if isinstance(default, list):  # a list of numbers (SimConfig.faults' vectors)
            if not isinstance(v, list):
                raise InputError(source, where, f"expected a list of numbers, got "
                                                f"{describe_json_value(v)}")
            kwargs[key] = [_config_value(float, x, source, f"{where}[{i}]", numbers_as_text)
                           for i, x in enumerate(v)]
            continue
        kwargs[key] = _config_value(type(default), v, source, where, numbers_as_text)
    try:
        return cls(**kwargs)
    except ConfigRangeError as e:
        raise InputError(source, f"{field}.{e.field}" if field else e.field, e.message) from None
    except (TypeError, ValueError) as e:
        raise InputError(source, field or "(top level)", str(e)) from None


def _config_value(kind: type, v: Any, source: str, where: str, numbers_as_text: bool):
    """``v`` checked against a config field's type ``kind`` (config_from_json)."""
    if kind is bool:
        if not isinstance(v, bool):
            raise InputError(source, where, f"expected true or false, got {describe_json_value(v)}")
    elif kind is int:
        if not is_json_int(v):
            raise InputError(source, where, f"expected an integer, got {describe_json_value(v)}")
    elif kind is str:
        if not isinstance(v, str):
            raise InputError(source, where, f"expected a string, got {describe_json_value(v)}")
    else:
        raw = v
        if numbers_as_text and isinstance(v, str):
            try:
                v = float(v)
            except ValueError:
                raise InputError(source, where, f"expected a number, got {v!r}") from None
        if not is_json_number(v):
            raise InputError(source, where, f"expected a number, got {describe_json_value(v)}")
        if not is_finite_json_number(v):
            raise InputError(source, where, f"must be finite, got {raw!r}")
        v = float(v)
    return v


def config_option(cls, path: str | os.PathLike | None):
    """The config of a command's ``--config`` option: ``cls`` from the YAML file ``path``
    (config_from_yaml), or the defaults ``cls()`` without one."""
    return cls() if path is None else config_from_yaml(cls, path)


def config_from_yaml(cls, path: str | os.PathLike):
    """A config dataclass ``cls`` (a SimConfig, a TrainConfig) from a YAML file.

    The YAML is read by Drake (``pydrake.common.yaml.yaml_load_data``), so a file that
    ``yaml_load_typed(schema=cls, filename=path)`` reads gives the same config; the keys
    and values are then checked by config_from_json, so that a bad file is one InputError
    naming the file and the dotted field (``crawl.stride``) where yaml_load_typed would
    raise one of several exception types, some without the field.  Keys left out keep
    their defaults; an empty file is the default config.
    """
    from pydrake.common.yaml import yaml_load_data
    from yaml import YAMLError

    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(src, "file", "no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise InputError(src, "file", f"cannot be read ({e})") from None
    try:
        doc = yaml_load_data(text)
    except YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "(top level)"
        what = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise InputError(src, where, f"not valid YAML: {what}") from None
    except Exception as e:  # Drake's loader on valid YAML it cannot take (a key 1: ...)
        raise InputError(src, "(top level)", f"cannot be read as a config: {type(e).__name__}: "
                                             f"{e} (keys must be names)") from None
    return config_from_json(cls, {} if doc is None else doc, src, "", numbers_as_text=True)


def first_difference(recorded: Any, current: dict) -> tuple[str, Any, Any] | None:
    """The first setting, in sorted dotted names (``crawl.stride``), in which a recorded
    config (nested dicts, as ``dataclasses.asdict`` gives) differs from ``current``:
    (name, recorded value, current value), "(none)" for a value one side lacks; None when
    they agree.  A recorded value that is not a dict differs as a whole (name "")."""
    if not isinstance(recorded, dict):
        return "", recorded, current
    a, b = _flat(recorded), _flat(current)
    for k in sorted(set(a) | set(b)):
        if a.get(k, "(none)") != b.get(k, "(none)"):
            return k, a.get(k, "(none)"), b.get(k, "(none)")
    return None


def _flat(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
    return out
