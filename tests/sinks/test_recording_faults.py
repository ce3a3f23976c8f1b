"""A full disk while a run writes its files (issue 11, defect 3).

The disk is filled without root: a child process sets ``RLIMIT_FSIZE`` and
ignores SIGXFSZ, so any write past the limit fails with EFBIG, the way a full
disk fails with ENOSPC. Rerun's own file sink (``rec.save``) then blocked
forever in ``flush``; every wait here is bounded, so the old code fails by
timeout instead of hanging the suite.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from heli_cli.cli.view import rerun_binary

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="RLIMIT_FSIZE/SIGXFSZ semantics of Linux")

DEADLINE_S = 120.0  # a failing write must end long before this (it takes ~1 s); the old code never ended

#: The child: warm up (imports, compiled kernel) without a limit, then run one job under it.
JOB_CHILD = r"""
import json, resource, signal, sys
from pathlib import Path
from heli_cli.config.compose import compose_config
from heli_cli.launch.job import execute

root, limit, overrides = Path(sys.argv[1]), int(sys.argv[2]), json.loads(sys.argv[3])
execute(compose_config("sim.T=0.05", *overrides[1:]), root / "warmup", [])
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
execute(compose_config(*overrides), root / "run", overrides)
"""

#: The child: one synthetic recording of 20 000 samples (~11 MB) under the limit.
RECORDING_CHILD = r"""
import resource, signal, sys
sys.path.insert(0, sys.argv[3])
from test_rerun_sink import synthetic_trajectory
from heli_cli.sinks.rerun_sink import write_recording

traj = synthetic_trajectory(n=20_000)
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[2]), resource.RLIM_INFINITY))
try:
    write_recording(sys.argv[1], traj, overrides=["case=1"])
except OSError as exc:
    print(f"OSError {exc.errno}")
"""


def run_child(code: str, *args: str) -> tuple[subprocess.CompletedProcess, float]:
    started = time.monotonic()
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=DEADLINE_S)
    return out, time.monotonic() - started


@pytest.mark.parametrize("limit", [100, 5_000, 3_000_000])
def test_a_full_disk_fails_the_recording_at_once_and_leaves_nothing(tmp_path, limit):
    """Limits before the header, inside the data and near the end: each used to hang in Rerun's flush."""
    out, elapsed = run_child(RECORDING_CHILD, str(tmp_path / "recording.rrd"), str(limit), str(Path(__file__).parent))
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "OSError 27", out.stdout  # EFBIG, raised to the caller
    assert list(tmp_path.iterdir()) == [], "temporary or partial file left behind"
    assert elapsed < 60, f"took {elapsed:.1f} s"


def job(tmp_path, limit: int, *overrides: str) -> dict:
    out, _ = run_child(JOB_CHILD, str(tmp_path), str(limit), json.dumps(list(overrides)))
    assert out.returncode == 0, out.stderr
    run = tmp_path / "run"
    assert not [p.name for p in run.iterdir() if p.name.startswith(".")], "temporary file left behind"
    return json.loads((run / "metrics.json").read_text())


def test_a_recording_lost_to_a_full_disk_is_a_warning_and_the_run_keeps_its_status(tmp_path):
    # ~30 kB of Parquet and ~2 kB of metrics.json fit under 100 kB; the ~320 kB recording does not
    payload = job(tmp_path, 100_000, "sim.T=0.3")
    assert payload["status"] == "ok", payload.get("error")
    assert len(payload["warnings"]) == 1 and payload["warnings"][0].startswith("rerun recording not written: OSError")
    assert "File too large" in payload["warnings"][0]
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["metrics.json", "timeseries.parquet"]


def test_a_time_series_lost_to_a_full_disk_makes_the_run_an_error(tmp_path):
    # the record of truth is not a view: losing it is a failed run (issue 11, defect 2)
    payload = job(tmp_path, 10_000, "sim.T=0.3", "rerun.enabled=false")
    assert payload["status"] == "error"
    assert "File too large" in payload["error"]
    assert sorted(p.name for p in (tmp_path / "run").iterdir()) == ["metrics.json"]


def test_the_in_memory_recording_has_the_content_rerun_save_writes(tmp_path):
    """Same recording id, same calls: ``rerun rrd compare`` (which ignores log_time) finds them equal."""
    import rerun as rr

    from heli_cli.sinks import rerun_layout as layout
    from heli_cli.sinks import rerun_sink

    sys.path.insert(0, str(Path(__file__).parent))
    from test_rerun_sink import LIMITS, synthetic_trajectory

    traj = synthetic_trajectory(n=201)

    def send(rec):
        rec.send_recording_name("case=1")
        rerun_sink.send_metadata(rec, ["case=1"], "sim:\n  T: 2.0\n", {"status": "ok", "t_end": 2.0})
        rerun_sink.send_trajectory(rec, traj, LIMITS)

    saved = rr.RecordingStream(layout.APPLICATION_ID, recording_id="same", make_default=False, make_thread_default=False)
    saved.save(tmp_path / "saved.rrd", default_blueprint=layout.blueprint(LIMITS))
    send(saved)
    saved.flush(timeout_sec=60)
    saved.disconnect()
    rerun_sink.write_stream(tmp_path / "memory.rrd", layout.APPLICATION_ID, "same", layout.blueprint(LIMITS), send)
    out = subprocess.run([rerun_binary(), "rrd", "compare", str(tmp_path / "saved.rrd"), str(tmp_path / "memory.rrd")],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    printed = subprocess.run([rerun_binary(), "rrd", "print", str(tmp_path / "memory.rrd")],
                             capture_output=True, text=True, timeout=60)
    assert "make_active: false, make_default: true" in printed.stdout  # the blueprint is the default, as with save()
    assert b"RRF2FOOT" in (tmp_path / "memory.rrd").read_bytes()[-16:]  # Rerun's footer (chunk manifest) ends the file
