"""A running job's ``status.json`` (``heli_cli/sinks/live_status.py``): written at its start, kept fresh, removed at
its end; a job that stopped without ending reads as ``stale``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time

from heli_cli.sinks import live_status
from heli_cli.sinks.run_folder import STATUS


def _wait_for(check, seconds=10.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if check():
            return True
        time.sleep(0.01)
    return False


def test_a_job_says_it_runs_once_it_ran_a_while_beats_at_a_bounded_rate_and_leaves_nothing(tmp_path):
    threads_before = set(threading.enumerate())  # another test of this worker process may have left its own
    live_status.begin(tmp_path)
    seen = []
    progress = live_status.beating(tmp_path, seen.append)
    progress(0.5)  # before FIRST_BEAT_S: a short job writes nothing
    assert seen == [0.5] and not (tmp_path / STATUS).exists()
    live_status._active[tmp_path]["due"] = 0.0  # FIRST_BEAT_S has passed
    progress(1.0)
    first = live_status.read_status(tmp_path)
    assert first["status"] == "running" and first["pid"] == os.getpid() and first["host"] == live_status.host()
    assert live_status.state(first) == "running" and first["started"] < first["heartbeat"]
    progress(2.0)  # within HEARTBEAT_S of the last beat: not rewritten
    assert live_status.read_status(tmp_path) == first and seen == [0.5, 1.0, 2.0]
    live_status._active[tmp_path]["due"] = 0.0  # HEARTBEAT_S has passed
    progress(3.0)
    assert live_status.read_status(tmp_path)["heartbeat"] > first["heartbeat"]
    assert live_status.read_status(tmp_path)["started"] == first["started"]
    live_status.end(tmp_path)
    assert not (tmp_path / STATUS).exists()
    live_status.beating(tmp_path)(4.0)  # a beat after the end brings nothing back
    assert not (tmp_path / STATUS).exists()
    assert set(threading.enumerate()) - threads_before == set()  # no thread of its own: forking sees no new thread


def test_a_job_shorter_than_the_first_beat_touches_nothing(tmp_path):
    live_status.begin(tmp_path)
    live_status.beating(tmp_path)(0.1)
    live_status.end(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_a_stopped_heartbeat_or_a_gone_process_is_stale(tmp_path):
    now = time.time()
    alive = {"status": "running", "pid": os.getpid(), "host": live_status.host(), "started": now, "heartbeat": now}
    assert live_status.state(alive, now) == "running"
    assert live_status.state(alive, now + live_status.STALE_AFTER_S + 1) == "stale"
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait(10)
    assert live_status.state({**alive, "pid": gone.pid}, now) == "stale"
    elsewhere = {**alive, "pid": gone.pid, "host": "another-host"}
    assert live_status.state(elsewhere, now) == "running"  # another host's pid cannot be checked here: its heartbeat counts


def test_a_damaged_status_file_is_no_status(tmp_path):
    (tmp_path / STATUS).write_text("{not json")
    assert live_status.read_status(tmp_path) is None
    (tmp_path / STATUS).write_text(json.dumps({"status": "running", "pid": "1", "host": "h", "started": 0, "heartbeat": 0}))
    assert live_status.read_status(tmp_path) is None
