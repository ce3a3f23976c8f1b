"""A running job's ``status.json``: it says the job runs, where, since when, and that it is still alive.

``begin(run_dir)`` writes ``{"status": "running", "pid", "host", "started", "heartbeat"}``
(times: seconds since the epoch, UTC) atomically into the job folder; one daemon thread
a process then rewrites the heartbeat of every job still running every
``HEARTBEAT_S`` seconds; ``end(run_dir)`` (after ``metrics.json`` is written) stops it
and removes the file, so a finished folder holds what it held before. A job killed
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

#: Seconds between two heartbeats of a running job.
HEARTBEAT_S = 5.0
#: A heartbeat older than this (seconds) means the job stopped without ending: ``stale``.
STALE_AFTER_S = 30.0
RUNNING, STALE = "running", "stale"

_lock = threading.Lock()
_active: dict[Path, dict] = {}
_beater: threading.Thread | None = None
_never = threading.Event()  # waited on with a timeout: the beat's bounded sleep


def host() -> str:
    return socket.gethostname()


def begin(run_dir: Path) -> None:
    """``status.json`` says the job in ``run_dir`` runs; the heartbeat thread keeps it fresh. Never raises:
    a job runs the same without its live status."""
    global _beater
    now = time.time()
    record = {"status": RUNNING, "pid": os.getpid(), "host": host(), "started": now, "heartbeat": now}
    folder = Path(run_dir)
    try:
        write_json(folder / STATUS, record)
    except Exception:  # noqa: BLE001  a full disk or a read-only folder: the job's own writes will say so
        return
    with _lock:
        _active[folder] = record
        if _beater is None or not _beater.is_alive():  # none yet, or this is a forked child (threads stay behind)
            _beater = threading.Thread(target=_beat, name="heli-heartbeat", daemon=True)
            _beater.start()


def _beat() -> None:
    """Every ``HEARTBEAT_S``: a new heartbeat for every job of this process still running."""
    while not _never.wait(HEARTBEAT_S):
        with _lock:
            jobs = list(_active.items())
        now = time.time()
        for folder, record in jobs:
            with _lock:
                if folder not in _active:  # ended meanwhile: its status.json is gone and stays gone
                    continue
                try:
                    write_json(folder / STATUS, {**record, "heartbeat": now})
                except Exception:  # noqa: BLE001  the next beat tries again; the reader calls it stale
                    pass


def end(run_dir: Path) -> None:
    """The job in ``run_dir`` ended (its metrics.json is written): no more heartbeats, ``status.json`` removed."""
    folder = Path(run_dir)
    with _lock:
        record = _active.pop(folder, None)
        if record is None:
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
