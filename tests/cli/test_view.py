"""``heli view``: collecting and naming recordings, the viewer command line, the web viewer."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from typer.testing import CliRunner

from heli_cli.cli import view as view_mod
from heli_cli.cli.app import app
from heli_cli.cli.view import ViewError, collect_recordings, viewer_command
from tests.cli.streams import read_line


def fake_run(folder: Path, overrides: list[str] | None, content: bytes = b"not parsed") -> Path:
    folder.mkdir(parents=True)
    (folder / "recording.rrd").write_bytes(content)
    if overrides is not None:
        (folder / "metrics.json").write_text(json.dumps({"status": "ok", "overrides": overrides}))
    return folder / "recording.rrd"


@pytest.fixture
def sweep(tmp_path):
    root = tmp_path / "outputs" / "sweeps" / "2025-01-02" / "10-00-00-000000"
    for num, case in enumerate((1, 2, 3)):
        fake_run(root / f"{num}_case={case}", [f'case="{case}"'])
    (root / "multirun.yaml").write_text("{}\n")
    (root / "1_case=2" / ".recording.rrd.abc.tmp").write_bytes(b"half-written")
    return root


def test_sweep_opens_as_three_named_recordings(sweep):
    recordings = collect_recordings([sweep])
    assert [r.name for r in recordings] == ["case=1", "case=2", "case=3"]
    assert all(r.path.name == "recording.rrd" for r in recordings)
    cmd = viewer_command([r.path for r in recordings], binary="rerun")
    assert [a for a in cmd if a.endswith(".rrd")] == [str(r.path) for r in recordings]
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1"


def test_sweep_jobs_sort_by_number(tmp_path):
    for num in (10, 2, 1):
        fake_run(tmp_path / f"{num}_x={num}", [f"x={num}"])
    assert [r.name for r in collect_recordings([tmp_path])] == ["x=1", "x=2", "x=10"]


def test_web_command_binds_loopback_only():
    cmd = viewer_command([Path("a.rrd")], web=True, web_port=9100, grpc_port=9101, binary="rerun")
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1"
    assert cmd[cmd.index("--web-viewer-port") + 1] == "9100" and cmd[cmd.index("--port") + 1] == "9101"
    assert "--web-viewer" in cmd


def test_run_folder_and_rrd_file_and_names(tmp_path):
    run = fake_run(tmp_path / "run", ["sim.T=5", "reference='paper'"])
    loose = tmp_path / "loose" / "mine.rrd"
    loose.parent.mkdir()
    loose.write_bytes(b"x")
    defaults = fake_run(tmp_path / "plain", [])
    found = collect_recordings([run.parent, loose, defaults])
    assert [(r.path, r.name) for r in found] == [(run, "sim.T=5 reference=paper"), (loose, "mine"), (defaults, "defaults")]


def test_names_from_hydra_snapshot_when_no_metrics(tmp_path):
    rrd = fake_run(tmp_path / "run", None)
    (rrd.parent / ".hydra").mkdir()
    (rrd.parent / ".hydra" / "overrides.yaml").write_text("- case=\"3\"\n- sim.T=2\n")
    assert collect_recordings([rrd.parent])[0].name == "case=3 sim.T=2"


def test_latest_under_outputs(tmp_path, sweep):
    outputs = tmp_path / "outputs"
    older = fake_run(outputs / "runs" / "2025-01-02" / "09-59-59-999999", ["case=1"])
    assert [r.name for r in collect_recordings([], outputs)] == ["case=1", "case=2", "case=3"]  # the sweep is newer
    newer = fake_run(outputs / "runs" / "2025-01-03" / "00-00-00-000001", ['case="2"'])
    assert [r.path for r in collect_recordings([], outputs)] == [newer]
    assert older.exists()


@pytest.mark.parametrize("make, message", [
    (lambda p: p.mkdir(), "no recordings found"),
    (lambda p: None, "no such file or folder"),
    (lambda p: p.write_text("x"), "not a .rrd recording"),
])
def test_bad_paths(tmp_path, make, message):
    target = tmp_path / "thing"
    make(target)
    with pytest.raises(ViewError, match=message):
        collect_recordings([target])


def test_cli_errors_are_one_line_exit_2(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "empty").mkdir()
    result = CliRunner().invoke(app, ["view", "empty"])
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        "heli: error: empty: no recordings found (runs write recording.rrd unless rerun.enabled=false)"]
    result = CliRunner().invoke(app, ["view"])
    assert result.exit_code == 2 and "no runs under outputs/" in result.output


def test_native_viewer_needs_a_display(tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    rrd = fake_run(tmp_path / "run", ["case=1"])
    started = []
    monkeypatch.setattr(view_mod.subprocess, "Popen", lambda *a, **k: started.append(a))
    result = CliRunner().invoke(app, ["view", str(rrd.parent)])
    assert result.exit_code == 2 and result.output.strip() == "heli: error: no display; use --web"
    assert started == []


def test_web_viewer_serves_on_loopback_and_stops(tmp_path):
    import numpy as np

    from heli_cli.sim.trajectory import AXIS_SIGNALS, SCALAR_SIGNALS, Trajectory
    from heli_cli.sinks.rerun_sink import write_recording

    t = np.linspace(0.0, 0.2, 21)
    signals = {n: np.zeros((t.size, 2)) for n in AXIS_SIGNALS} | {n: np.zeros(t.size) for n in SCALAR_SIGNALS}
    traj = Trajectory(t, signals, "ok", 0.2)
    rrd = write_recording(tmp_path / "run" / "recording.rrd", traj, overrides=['case="1"'])
    proc = subprocess.Popen([sys.executable, "-m", "heli_cli", "view", "--web", "--timeout", "60", str(rrd.parent)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        url = read_line(proc.stdout, timeout=90).strip()
        assert url.startswith("http://127.0.0.1:"), (url, proc.stderr.read() if proc.poll() is not None else "")
        root = url.split("/?")[0] + "/"
        with urllib.request.urlopen(root, timeout=10) as response:
            assert response.status == 200
            assert b"<html" in response.read(2000).lower()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 130
        with pytest.raises(OSError):  # the viewer went with it
            urllib.request.urlopen(root, timeout=2)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def test_cli_import_stays_light():
    code = "import sys, heli_cli.cli.app; print(sorted(m for m in ('rerun', 'rerun_bindings', 'pandas') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and out.stdout.strip() == "[]", out.stderr


@pytest.mark.parametrize("port", ["99999", "65536", "0", "-1", "http", "1.5", ""])
def test_a_bad_port_is_one_line_exit_2(tmp_path, monkeypatch, port):
    rrd = fake_run(tmp_path / "run", ["case=1"])
    started = []
    monkeypatch.setattr(view_mod.subprocess, "Popen", lambda *a, **k: started.append(a))
    result = CliRunner().invoke(app, ["view", "--web", "--port", port, str(rrd.parent)])
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("heli: error: --port: ") and "1..65535" in lines[0], result.output
    assert started == []


def test_ports_in_range_are_taken():
    assert view_mod.check_port("1") == 1 and view_mod.check_port("65535") == 65535
    assert view_mod.check_port(None) == 0  # not given: heli picks a free port


def _children(pid: int) -> list[int]:
    with open(f"/proc/{pid}/task/{pid}/children") as f:
        return [int(c) for c in f.read().split()]


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for a reaper counts as gone: it serves nothing)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux")
def test_the_web_viewer_dies_with_a_killed_heli_view(tmp_path):
    rrd = fake_run(tmp_path / "run", ["case=1"])
    rrd.unlink()
    _tiny_recording(rrd)
    proc = subprocess.Popen([sys.executable, "-m", "heli_cli", "view", "--web", "--timeout", "60", str(rrd.parent)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        url = read_line(proc.stdout, timeout=90).strip()
        assert url.startswith("http://127.0.0.1:"), (url, proc.stderr.read() if proc.poll() is not None else "")
        viewers = _children(proc.pid)
        assert len(viewers) == 1 and _alive(viewers[0])
        proc.kill()  # SIGKILL: heli gets no chance to stop the viewer itself
        proc.wait(timeout=10)
        deadline = time.monotonic() + 20
        while _alive(viewers[0]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(viewers[0]), "the viewer outlived heli view"
        with pytest.raises(OSError):
            urllib.request.urlopen(url.split("/?")[0] + "/", timeout=2)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # the session: whatever is left of heli and the viewer
        except ProcessLookupError:
            pass
        proc.wait()


def _tiny_recording(target: Path) -> Path:
    import numpy as np

    from heli_cli.sim.trajectory import AXIS_SIGNALS, SCALAR_SIGNALS, Trajectory
    from heli_cli.sinks.rerun_sink import write_recording

    t = np.linspace(0.0, 0.2, 21)
    signals = {n: np.zeros((t.size, 2)) for n in AXIS_SIGNALS} | {n: np.zeros(t.size) for n in SCALAR_SIGNALS}
    return write_recording(target, Trajectory(t, signals, "ok", 0.2), overrides=['case="1"'])
