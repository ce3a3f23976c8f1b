"""``heli view --live SWEEP``: a running sweep's jobs streamed as they finish, on 127.0.0.1 only."""

from __future__ import annotations

import inspect
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
from in_process import heli_main

from tests.tables.test_table import m, make_job, make_sweep

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)

HELI = [sys.executable, "-m", "heli_cli"]


def _headless_env() -> dict:
    return {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}


def _stores(rrd: Path) -> dict[str, set[str]]:
    """{recording name: entity paths} of every recording in ``rrd``, read back with rerun's chunk reader."""
    from rerun.chunk import RrdReader

    reader = RrdReader(rrd)
    out = {}
    for entry in reader.recordings():
        out[entry.recording_id] = {chunk.entity_path for chunk in reader.stream(store=entry)}
    return out


def _read_until(stream, text: str, timeout: float) -> str:
    """What an unbuffered pipe gives until ``text`` is in it; AssertionError after ``timeout`` seconds."""
    import selectors

    selector = selectors.DefaultSelector()
    selector.register(stream, selectors.EVENT_READ)
    seen, deadline = b"", time.monotonic() + timeout
    while text.encode() not in seen:
        left = deadline - time.monotonic()
        if left <= 0 or not selector.select(timeout=left):
            raise AssertionError(f"{text!r} not within {timeout} s: {seen.decode(errors='replace')}")
        chunk = os.read(stream.fileno(), 65536)
        if not chunk:
            raise AssertionError(f"{text!r} not before the pipe closed: {seen.decode(errors='replace')}")
        seen += chunk
    return seen.decode(errors="replace")


def _wait_for(predicate, timeout: float, what: str, proc: subprocess.Popen | None = None):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"{what}: the process ended first ({proc.returncode}): {proc.stderr.read()}")
        time.sleep(0.05)
    raise AssertionError(f"{what}: not within {timeout} s")


@pytest.mark.slow
def test_live_view_beside_a_running_sweep_saves_every_job_s_recording_and_blueprint(tmp_path):
    values = ("0.2", "0.25", "0.3")
    sweep = subprocess.Popen([*HELI, "run", "-m", "case=1", "sim.T=" + ",".join(values), "hydra.sweep.dir=sw"],
                             cwd=tmp_path, env=_headless_env(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    live = None
    try:
        _wait_for(lambda: (tmp_path / "sw" / "multirun.yaml").is_file(), 60, "the sweep's multirun.yaml", sweep)
        live = subprocess.Popen([*HELI, "view", "--live", "sw", "--save", "live.rrd", "--interval", "0.2"], cwd=tmp_path,
                                env=_headless_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert sweep.wait(120) == 0, sweep.stderr.read()
        out, err = live.communicate(timeout=60)
    finally:
        for proc in (sweep, live):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait(10)
    assert live.returncode == 0, err
    assert "the sweep is finished: 3 recording(s) streamed of 3" in err and "wrote live.rrd: 3 job recording(s)" in err
    assert err.index("the sweep is finished") < err.index("wrote live.rrd")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a file with rerun's footer: no legacy-format warning
        stores = _stores(tmp_path / "live.rrd")
    assert sorted(name.rsplit("_", 1)[0] for name in stores) == sorted(f"case=1_sim.T={v}" for v in values)
    for entities in stores.values():
        assert {"/tracking/pitch/output", "/error/yaw/z1", "/input/u/V_p", "/meta/metrics"} <= entities
    from rerun.chunk import RrdReader

    assert RrdReader(tmp_path / "live.rrd").blueprints(), "the sweep's blueprint travels with its jobs"
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")], "no temporary file left"


def test_a_job_without_a_recording_gets_it_made_from_its_folder_and_sent(tmp_path, monkeypatch):
    """A sweep of more than 32 jobs leaves the recordings to heli view: the live view makes each as it sends it."""
    from heli_cli.cli import view_live

    made = []
    job = tmp_path / "0_case=1"
    job.mkdir()
    monkeypatch.setattr("heli_cli.launch.recordings.missing_recordings", lambda folder: [folder])
    monkeypatch.setattr("heli_cli.launch.recordings.make_recording", lambda folder: made.append(folder) or folder / "r.rrd")
    assert view_live.recording_of(job) == job / "r.rrd" and made == [job]
    (job / "recording.rrd").write_bytes(b"RRF")
    assert view_live.recording_of(job) == job / "recording.rrd" and made == [job]


def test_a_symlinked_recording_is_not_sent(tmp_path, capsys):
    from heli_cli.cli import view_live

    job = tmp_path / "0_case=1"
    job.mkdir()
    (tmp_path / "elsewhere.rrd").write_bytes(b"RRF")
    (job / "recording.rrd").symlink_to(tmp_path / "elsewhere.rrd")
    assert view_live.recording_of(job) is None
    assert "is a symlink: not shown" in capsys.readouterr().err


def _sweep(tmp_path):
    sw = make_sweep(tmp_path / "sw", 1)
    make_job(sw / "0_case=1", ["case=1"], m(0.1, 0.2))
    return sw


@pytest.mark.parametrize("args, message", [
    (["--live", "."], "--live: not a sweep folder (no multirun.yaml): ."),
    (["--live", "sw", "sw"], "--live: takes one sweep folder, got 2 paths"),
    (["--live"], "--live: no sweep under outputs/sweeps (start one with heli run -m, or give its folder)"),
    (["--live", "sw", "--save", "out.txt"], "--save: must name an .rrd file, got out.txt"),
    (["--live", "sw", "--save", "taken.rrd"], "--save: taken.rrd exists; heli replaces no file it did not make"),
    (["--live", "sw", "--save", "nowhere/out.rrd"], "--save: nowhere is not a folder"),
    (["--live", "sw", "--interval", "0"], "--interval: must be in 0.1..60 seconds, got 0"),
    (["--live", "sw", "--idle", "0.5"], "--idle: must be in 1..86400 seconds, got 0.5"),
    (["--live", "sw", "--port", "0"], "--port: must be an integer in 1..65535"),
    (["sw", "--save", "out.rrd"], "--save: only with --live"),
])
def test_bad_live_arguments_are_one_line_and_exit_2(tmp_path, args, message):
    _sweep(tmp_path)
    (tmp_path / "taken.rrd").write_bytes(b"the user's")
    done = heli_main("view", *args, cwd=tmp_path)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and message in done.stderr, done.stderr
    assert (tmp_path / "taken.rrd").read_bytes() == b"the user's" and not (tmp_path / "out.rrd").exists()


def test_without_a_path_the_live_view_streams_the_latest_sweep(tmp_path, monkeypatch):
    from heli_cli.cli.view_live import check_live

    for stamp in ("2026-01-02/09-00-00-000000", "2026-01-02/10-00-00-000000", "2026-01-01/23-00-00-000000"):
        (tmp_path / "outputs" / "sweeps" / stamp).mkdir(parents=True)
        (tmp_path / "outputs" / "sweeps" / stamp / "multirun.yaml").write_text("{}\n")
    monkeypatch.chdir(tmp_path)
    assert check_live([], None, 1.0, 120.0) == Path("outputs/sweeps/2026-01-02/10-00-00-000000")


def test_without_a_display_a_live_view_needs_web_or_save(tmp_path, monkeypatch):
    _sweep(tmp_path)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    done = heli_main("view", "--live", "sw", cwd=tmp_path)
    assert done.returncode == 2 and done.stderr == "heli: error: no display; use --web, or --save FILE.rrd\n"


def test_every_server_binds_and_every_stream_connects_to_loopback_only():
    from heli_cli.cli import view, view_live
    from heli_cli.sinks import rerun_live

    assert rerun_live.LOOPBACK == view.LOOPBACK == "127.0.0.1"
    assert list(inspect.signature(rerun_live.grpc_url).parameters) == ["port"], "an address is a port, never a host"
    assert rerun_live.LiveStream([9876, 9877]).urls == ["rerun+http://127.0.0.1:9876/proxy", "rerun+http://127.0.0.1:9877/proxy"]
    for cmd in (view_live.viewer_server_command("rerun", 9876), view_live.viewer_server_command("rerun", 9876, 9090)):
        assert cmd[cmd.index("--bind") + 1] == "127.0.0.1" and "0.0.0.0" not in cmd
    with pytest.raises(ValueError, match="port: must be an integer in 1..65535"):
        rerun_live.grpc_url(0)


def _outward_address() -> str:
    """An address of this machine that is not loopback (a UDP 'connect' sends nothing)."""
    with socket_udp() as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: never routed
            address = s.getsockname()[0]
        except OSError:
            address = "0.0.0.0"
    if address.startswith("127.") or address == "0.0.0.0":
        pytest.skip("this machine has no address but loopback")
    return address


def socket_udp():
    import socket

    return socket.socket(socket.AF_INET, socket.SOCK_DGRAM)


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    """A real run folder of ``case=1 sim.T=0.2``, with its recording."""
    root = tmp_path_factory.mktemp("run")
    done = heli_main("run", "case=1", "sim.T=0.2", "hydra.run.dir=run", cwd=root)
    assert done.returncode == 0, done.stderr
    return root / "run"


def test_the_saved_stream_holds_each_recording_whole_and_leaves_no_temporary_file(tmp_path, finished_run):
    """``--save`` keeps the job files themselves: the saved file holds every entity of each recording sent, its
    static metadata and properties too (the last chunks of its file, the ones a server stopped right after the
    send could leave out), and its blueprint."""
    from rerun.chunk import RrdReader

    from heli_cli.cli.view import rerun_binary
    from heli_cli.cli.view_live import SavedStream

    source = finished_run / "recording.rrd"
    saved = SavedStream(rerun_binary(), tmp_path / "s.rrd")
    saved.send(source)
    assert saved.finish() == tmp_path / "s.rrd"
    entities = _stores(tmp_path / "s.rrd")
    assert entities == _stores(source) and "/meta/metrics" in next(iter(entities.values()))
    assert RrdReader(tmp_path / "s.rrd").blueprints()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.rrd"]


def test_a_recording_not_appended_whole_is_left_out_of_the_saved_file(tmp_path, finished_run, monkeypatch):
    """A full disk in the middle of a job's file: the stream is cut back to the recordings before it, so the
    next ones and the saved file are whole; nothing sent, nothing written."""
    import errno
    import shutil

    from heli_cli.cli.view import rerun_binary
    from heli_cli.cli.view_live import SavedStream

    source = finished_run / "recording.rrd"
    saved = SavedStream(rerun_binary(), tmp_path / "s.rrd")
    copy = shutil.copyfileobj

    def disk_full(src, out, *args):
        out.write(src.read(1000))
        out.flush()
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(shutil, "copyfileobj", disk_full)
    with pytest.raises(OSError, match="No space left"):
        saved.send(source)
    assert saved.raw.stat().st_size == 0 and saved.sent == 0
    monkeypatch.setattr(shutil, "copyfileobj", copy)
    saved.send(source)
    assert saved.finish() == tmp_path / "s.rrd" and _stores(tmp_path / "s.rrd") == _stores(source)

    empty = SavedStream(rerun_binary(), tmp_path / "none.rrd")
    assert empty.finish() is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.rrd"]


@pytest.mark.slow
def test_ctrl_c_ends_the_stream_and_keeps_what_was_streamed_in_the_saved_file(tmp_path, finished_run):
    """A sweep of two jobs, one finished: the stream is interrupted while it waits for the second."""
    import signal

    sw = _one_job_sweep(tmp_path, finished_run, cases="1,2")
    size = (sw / "0_case=1" / "recording.rrd").stat().st_size
    live = subprocess.Popen([*HELI, "view", "--live", "sw", "--save", "live.rrd", "--interval", "0.1"], cwd=tmp_path,
                            env=_headless_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        streamed = lambda: any(f.stat().st_size >= size for f in tmp_path.glob(".live.rrd.*.tmp/stream.rrd"))
        _wait_for(streamed, 60, "the first job's recording kept for --save", live)
        assert not (tmp_path / "live.rrd").exists(), "the file appears only when the stream ends"
        live.send_signal(signal.SIGINT)
        out, err = live.communicate(timeout=60)
    finally:
        if live.poll() is None:
            live.kill()
            live.wait(10)
    assert live.returncode == 130, err
    assert "wrote live.rrd: 1 job recording(s)\n" in err, err
    assert "Traceback" not in err, err
    assert [name.rsplit("_", 1)[0] for name in _stores(tmp_path / "live.rrd")] == ["case=1_sim.T=0.2"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["live.rrd", "sw"]


def _one_job_sweep(tmp_path, finished_run, cases="1"):
    import shutil

    sw = make_sweep(tmp_path / "sw", cases)
    shutil.copytree(finished_run, sw / "0_case=1")
    return sw


@pytest.mark.slow
def test_a_live_web_view_serves_on_loopback_stays_open_after_the_sweep_and_ends_with_heli(tmp_path, finished_run):
    import signal
    import socket
    import urllib.parse
    import urllib.request

    from tests.cli.streams import read_line

    _one_job_sweep(tmp_path, finished_run)
    live = subprocess.Popen([*HELI, "view", "--live", "sw", "--web", "--timeout", "60", "--interval", "0.1"], cwd=tmp_path,
                            env=_headless_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, bufsize=0,
                            start_new_session=True)
    try:
        url = read_line(live.stdout, timeout=90, what="heli view --live --web").decode().strip()
        assert url.startswith("http://127.0.0.1:"), url
        grpc = urllib.parse.urlparse(urllib.parse.parse_qs(urllib.parse.urlparse(url).query)["url"][0])
        assert grpc.hostname == "127.0.0.1"
        err = _read_until(live.stderr, "the viewer stays open", timeout=60)
        assert "the sweep is finished: 1 recording(s) streamed of 1" in err, err
        with urllib.request.urlopen(url.split("/?")[0] + "/", timeout=10) as response:
            assert response.status == 200
        live.send_signal(signal.SIGTERM)
        assert live.wait(30) == 130
    finally:
        if live.poll() is None:
            os.killpg(live.pid, signal.SIGKILL)
            live.wait(10)

    def refused() -> bool:
        try:
            socket.create_connection(("127.0.0.1", grpc.port), timeout=1.0).close()
            return False
        except OSError:
            return True

    _wait_for(refused, 30, "the viewer's gRPC server gone with heli view")


class _Sink:
    """A ``LiveStream`` that keeps what it is sent."""

    def __init__(self):
        self.sent_paths = []

    def send(self, rrd):
        self.sent_paths.append(rrd)


class _Server:
    def __init__(self, returncode=None):
        self.returncode = returncode

    def poll(self):
        return self.returncode


def _finished_sweep(tmp_path, jobs=2):
    sw = make_sweep(tmp_path / "sw", jobs)
    for num in reversed(range(jobs)):
        (make_job(sw / f"{num}_case={num + 1}", [f"case={num + 1}"], m(0.1, 0.2)) / "recording.rrd").write_bytes(b"RRF")
    return sw


def test_the_stream_sends_each_finished_job_once_in_order_and_stops_when_the_sweep_is_done(tmp_path):
    from heli_cli.cli.view_live import LiveOptions, stream

    sw = _finished_sweep(tmp_path)
    sink = _Sink()
    options = LiveOptions(sw, False, 0, 30.0, None, 0.1, 120.0)
    assert stream(options, [sink, sink], _Server()) == ("done", 2)
    first, second = sw / "0_case=1" / "recording.rrd", sw / "1_case=2" / "recording.rrd"
    assert sink.sent_paths == [first, first, second, second]  # each job to every sink


def test_a_closed_viewer_stops_the_stream_before_the_next_send(tmp_path):
    from heli_cli.cli.view_live import LiveOptions, stream

    sw = _finished_sweep(tmp_path)
    sink = _Sink()
    options = LiveOptions(sw, False, 0, 30.0, None, 0.1, 120.0)
    assert stream(options, [sink], _Server(0)) == ("closed", 2)
    assert sink.sent_paths == []
