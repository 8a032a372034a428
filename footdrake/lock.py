"""One writer per output folder: a lock file that names its holder.

``evaluate``, ``ladder`` and ``reproduce`` write records and tables into their ``--out``
folder; two of them at once would mix and overwrite each other's files.  ``output_lock``
takes the folder for the time a command works in it: it creates ``.footdrake.lock`` there
(atomically: only one process can create it) holding the process id, host and command.  A
second command on the same folder is refused with one line naming the folder and the
holder's process id.  A lock left behind by a process that no longer runs on this host (a
killed command) is taken over.  Within one process the lock is re-entrant: ``reproduce``
holds it while its ``evaluate`` runs in the same folder.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import sys
import time
from pathlib import Path

from footdrake.errors import InputError
from footdrake.io import reported_as

LOCK_NAME = ".footdrake.lock"
FRESH_UNREADABLE_S = 5.0
"""A lock file that cannot be read yet (its holder is writing it) counts as held for this
long after it was made [s]; an older unreadable one is stale."""

_HELD: dict[str, int] = {}


def _holder(path: Path) -> dict | None:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        return doc if isinstance(doc, dict) and isinstance(doc.get("pid"), int) else None
    except (OSError, ValueError):
        return None


def _alive(holder: dict) -> bool:
    """Whether the lock's holder may still run: on another host we cannot tell, so yes."""
    if holder.get("host") != socket.gethostname():
        return True
    try:
        os.kill(holder["pid"], 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # it runs, as another user
    return True


@contextlib.contextmanager
def output_lock(option: str, folder: str | os.PathLike):
    """Holds ``folder``'s lock while the block runs (the folder is made if missing).

    Raises InputError(option, folder, ...) naming the holder's process id when another
    running process holds it.  A folder made here that holds no file at the end is
    removed again.
    """
    folder = Path(folder)
    created = not folder.exists()
    with reported_as(option, folder):
        folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    key = str(path.resolve())
    if key in _HELD:
        _HELD[key] += 1
        try:
            yield
        finally:
            _HELD[key] -= 1
        return
    mine = {"pid": os.getpid(), "host": socket.gethostname(), "command": " ".join(sys.argv)}
    for _ in range(100):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            holder = _holder(path)
            if holder is None:
                try:
                    age = time.time() - path.stat().st_mtime
                except FileNotFoundError:
                    continue  # released meanwhile: try again
                if age < FRESH_UNREADABLE_S:
                    raise InputError(option, str(folder), f"in use by another command (lock "
                                     f"file {path} is being written)") from None
            elif _alive(holder):
                raise InputError(option, str(folder),
                                 f"in use by process {holder['pid']} on {holder.get('host')} "
                                 f"({holder.get('command', '?')}); wait for it to finish or "
                                 f"stop it") from None
            with contextlib.suppress(FileNotFoundError):
                path.unlink()  # stale: its holder is gone
            continue
        except OSError as e:
            raise InputError(option, str(folder), f"cannot lock: {e.strerror or e}") from None
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(mine, f)
        break
    else:
        raise InputError(option, str(folder), f"could not take the lock {path}")
    _HELD[key] = 1
    try:
        yield
    finally:
        del _HELD[key]
        if (_holder(path) or {}).get("pid") == mine["pid"]:
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
        if created and not any(p.is_file() for p in folder.rglob("*")):
            # A command refused before it wrote anything leaves no folder behind (nor the
            # empty runs/ folder it made for its records).
            with contextlib.suppress(OSError):
                shutil.rmtree(folder)
