"""Atomic file writes, JSON reads that report bad files as InputError, file hashes."""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from footdrake.errors import InputError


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
