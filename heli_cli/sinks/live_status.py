"""A running job's ``status.json``: it says the job runs, where, since when, and that it is still alive.

``begin(run_dir)`` writes ``{"status": "running", "pid", "host", "started", "heartbeat"}``
(times: seconds since the epoch, UTC) atomically into the job folder; the simulation's
progress calls (between two chunks of the integration, ``beating``) rewrite the heartbeat
at most every ``HEARTBEAT_S`` seconds; ``end(run_dir)`` (after ``metrics.json`` is
written) removes the file, so a finished folder holds what it held before. No thread:
another Python thread would change how the process records (``sinks/rerun_sink.py:
without_pandas``) and forks (``sinks/helper_process.py``). A job killed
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

_lock = threading.Lock()  # begin, beat and end may come from a launcher's writer thread
_active: dict[Path, dict] = {}


def host() -> str:
    return socket.gethostname()


def begin(run_dir: Path) -> None:
    """``status.json`` says the job in ``run_dir`` runs. Never raises: a job runs the same without it."""
    now = time.time()
    record = {"status": RUNNING, "pid": os.getpid(), "host": host(), "started": now, "heartbeat": now}
    folder = Path(run_dir)
    with _lock:
        try:
            write_json(folder / STATUS, record)
        except Exception:  # noqa: BLE001  a full disk or a read-only folder: the job's own writes will say so
            return
        _active[folder] = {**record, "beaten": time.monotonic()}


def beat(run_dir: Path) -> None:
    """A new heartbeat for the job in ``run_dir``, if its last is ``HEARTBEAT_S`` old (else nothing)."""
    folder = Path(run_dir)
    record = _active.get(folder)
    if record is None or time.monotonic() - record["beaten"] < HEARTBEAT_S:
        return
    with _lock:
        if folder not in _active:  # ended meanwhile: its status.json is gone and stays gone
            return
        record["beaten"] = time.monotonic()
        try:
            write_json(folder / STATUS, {k: v for k, v in record.items() if k != "beaten"} | {"heartbeat": time.time()})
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
        if _active.pop(folder, None) is None:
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
