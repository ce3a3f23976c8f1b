"""A running job's ``status.json``: it says the job runs, where, since when, and that it is still alive.

``begin(run_dir)`` notes the job's start; the simulation's progress calls (between two
chunks of the integration, ``beating``) write ``{"status": "running", "pid", "host",
"started", "heartbeat"}`` (times: seconds since the epoch, UTC) atomically into the job
folder once the job has run ``FIRST_BEAT_S``, then rewrite the heartbeat at most every
``HEARTBEAT_S`` seconds; ``end(run_dir)`` (after ``metrics.json`` is written) removes the
file, so a finished folder holds what it held before. A job shorter than ``FIRST_BEAT_S``
writes nothing (a sweep of short jobs pays no file per job). No thread: a second Python
thread in the process is one more thing a fork (``launch/workers.py``) must not copy mid-write. A job killed
outright leaves its ``status.json`` behind: ``state`` reads it as ``stale`` once the
heartbeat is older than ``STALE_AFTER_S``, or at once when its pid is gone on this host,
never as ``running`` for ever.

Nothing here touches the simulation: the file is written beside the job's files, by name.
"""

from __future__ import annotations

import os
import socket
import threading
import time
from pathlib import Path

from heli_cli.sinks.files import write_json
from heli_cli.sinks.run_folder import STATUS
from heli_cli.sinks.safe_read import JSON_BYTES, Unreadable, read_bytes

#: Seconds a job runs before its status.json is first written, and between two heartbeats.
FIRST_BEAT_S, HEARTBEAT_S = 1.0, 5.0
#: A heartbeat older than this (seconds) means the job stopped without ending: ``stale``.
STALE_AFTER_S = 30.0
RUNNING, STALE = "running", "stale"

_lock = threading.Lock()  # begin, beat and end may come from a launcher's writer thread
_active: dict[Path, dict] = {}


def host() -> str:
    return socket.gethostname()


def begin(run_dir: Path) -> None:
    """The job in ``run_dir`` starts: its first heartbeat is due ``FIRST_BEAT_S`` from now."""
    now = time.time()
    record = {"status": RUNNING, "pid": os.getpid(), "host": host(), "started": now, "heartbeat": now}
    with _lock:
        _active[Path(run_dir)] = {"record": record, "due": time.monotonic() + FIRST_BEAT_S, "written": False}


def beat(run_dir: Path) -> None:
    """``status.json`` with a new heartbeat for the job in ``run_dir``, if one is due (else nothing).
    Never raises: a job runs the same without its live status."""
    folder = Path(run_dir)
    job = _active.get(folder)
    if job is None or time.monotonic() < job["due"]:
        return
    with _lock:
        if folder not in _active:  # ended meanwhile: its status.json is gone and stays gone
            return
        job["due"] = time.monotonic() + HEARTBEAT_S
        try:
            write_json(folder / STATUS, {**job["record"], "heartbeat": time.time()})
            job["written"] = True
        except Exception:  # noqa: BLE001  the next beat tries again; a reader calls it stale meanwhile
            pass


def beating(run_dir: Path, progress=None):
    """``progress`` (a simulation's progress callback, or None) that also beats the job's heartbeat."""
    def call(*args, **kwargs):
        beat(run_dir)
        if progress is not None:
            return progress(*args, **kwargs)
        return None

    return call


def end(run_dir: Path) -> None:
    """The job in ``run_dir`` ended (its metrics.json is written): ``status.json`` removed."""
    folder = Path(run_dir)
    with _lock:
        job = _active.pop(folder, None)
        if job is None or not job["written"]:
            return
        try:
            (folder / STATUS).unlink(missing_ok=True)
        except OSError:
            pass


def read_status(folder: Path) -> dict | None:
    """The job folder's ``status.json`` as written by ``begin``, or None (absent, unreadable, not that shape)."""
    import json

    try:
        data = json.loads(read_bytes(Path(folder) / STATUS, JSON_BYTES))
    except (FileNotFoundError, Unreadable, OSError, ValueError, RecursionError):
        return None
    if not isinstance(data, dict) or data.get("status") != RUNNING:
        return None
    for key in ("started", "heartbeat"):
        if not isinstance(data.get(key), (int, float)) or isinstance(data.get(key), bool):
            return None
    if not isinstance(data.get("pid"), int) or not isinstance(data.get("host"), str):
        return None
    return data


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, ValueError):
        return pid > 0  # someone else's process: alive; a pid out of range: not a process
    return pid > 0


def state(status: dict, now: float | None = None) -> str:
    """``running`` or ``stale`` for a ``read_status`` record: stale when the heartbeat is older than
    ``STALE_AFTER_S`` or (on this host) its process is gone."""
    now = time.time() if now is None else now
    if now - status["heartbeat"] > STALE_AFTER_S:
        return STALE
    if status["host"] == host() and not _pid_alive(status["pid"]):
        return STALE
    return RUNNING
