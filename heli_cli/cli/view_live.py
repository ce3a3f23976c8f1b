"""``heli view --live SWEEP``: a running sweep's jobs streamed into one Rerun viewer as they finish.

Every ``--interval`` seconds the sweep folder is polled (``tables/live_jobs.py``); each
newly finished job's recording (made from its folder when the sweep left it to
``heli view``, as ``heli view SWEEP`` does: ``launch/recordings.py``) is sent once,
with the sweep's blueprint, to the viewer (``sinks/rerun_live.py``). The stream ends
when every job of the sweep finished, after ``--idle`` seconds without a job running
or finishing, when the viewer is closed, or on Ctrl-C; the viewer then stays open
until it is closed. ``--save PATH`` also keeps every recording streamed (instead of a
native viewer; with ``--web``, beside it): each job's file is appended, whole, to a
temporary file beside ``PATH`` as it is sent, and ``rerun rrd merge`` writes ``PATH``,
complete, when the stream ends. The saved file holds exactly the job files read, however
late the viewer takes them in. Every server is started by heli on 127.0.0.1 with heli's
own environment (``environment.program_env``).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import typer

from heli_cli.cli.viewer_process import (LOOPBACK, ViewError, free_port, has_display, interrupt, quiet, rerun_binary,
                                         stop, wait_http, web_url)

#: --interval and --idle ranges [s], as ``heli watch`` takes them.
INTERVAL_RANGE, IDLE_RANGE = (0.1, 60.0), (1.0, 86400.0)
#: The longest wait for a server heli starts to accept connections, and for the saved file to be finished [s].
START_TIMEOUT_S, SAVE_TIMEOUT_S = 30.0, 60.0


@dataclass(frozen=True)
class LiveOptions:
    sweep: Path
    web: bool
    port: int
    timeout: float
    save: Path | None
    interval: float
    idle: float


def check_live(paths: list[Path], save: Path | None, interval: float, idle: float) -> Path:
    """The one sweep folder ``--live`` streams; raises ViewError naming the bad argument."""
    from heli_cli.sinks.run_folder import is_sweep

    if len(paths) > 1:
        raise ViewError(f"--live: takes one sweep folder, got {len(paths)} paths")
    sweep = paths[0] if paths else latest_sweep(Path("outputs"))
    if not sweep.is_dir() or not is_sweep(sweep):
        raise ViewError(f"--live: not a sweep folder (no multirun.yaml): {sweep}")
    if not INTERVAL_RANGE[0] <= interval <= INTERVAL_RANGE[1]:
        raise ViewError(f"--interval: must be in {INTERVAL_RANGE[0]:g}..{INTERVAL_RANGE[1]:g} seconds, got {interval:g}")
    if not IDLE_RANGE[0] <= idle <= IDLE_RANGE[1]:
        raise ViewError(f"--idle: must be in {IDLE_RANGE[0]:g}..{IDLE_RANGE[1]:g} seconds, got {idle:g}")
    if save is not None:
        check_save(save)
    return sweep


def latest_sweep(outputs: Path) -> Path:
    """The newest sweep folder under ``outputs/sweeps`` (names are <date>/<time>)."""
    sweeps = [folder for folder in (outputs / "sweeps").glob("*/*") if folder.is_dir()]
    if not sweeps:
        raise ViewError(f"--live: no sweep under {outputs}/sweeps (start one with heli run -m, or give its folder)")
    return max(sweeps, key=lambda folder: (folder.parent.name, folder.name))


def check_save(save: Path) -> None:
    """``--save``: a new ``.rrd`` path in an existing folder (heli replaces no file it did not make)."""
    if save.suffix != ".rrd":
        raise ViewError(f"--save: must name an .rrd file, got {save}")
    if os.path.lexists(save):
        raise ViewError(f"--save: {save} exists; heli replaces no file it did not make: give a new path")
    if not save.parent.is_dir():
        raise ViewError(f"--save: {save.parent} is not a folder")


def wait_port(port: int, timeout: float, process: subprocess.Popen) -> bool:
    """Poll until a server accepts connections on ``LOOPBACK``:``port``, ``timeout`` [s] passes or ``process`` exits."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            return False
        try:
            with socket.create_connection((LOOPBACK, port), timeout=1.0):
                return True
        except OSError:
            time.sleep(0.05)
    return False


def viewer_server_command(binary: str, grpc_port: int, web_port: int | None = None) -> list[str]:
    """A viewer with its gRPC server on 127.0.0.1 (Rerun's default bind is 0.0.0.0); a web viewer with ``web_port``."""
    cmd = [binary, "--bind", LOOPBACK, "--port", str(grpc_port), "--expect-data-soon"]
    if web_port is not None:
        cmd += ["--web-viewer", "--web-viewer-port", str(web_port)]
    return cmd


class SavedStream:
    """``--save``: the job recordings streamed, appended to a temporary file beside ``target`` as each is sent,
    merged into ``target`` (Rerun's footer added) by ``rerun rrd merge`` at the end."""

    def __init__(self, binary: str, target: Path):
        self.binary, self.target = binary, target
        self.folder = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
        self.raw = self.folder / "stream.rrd"
        self.raw.touch()
        self.sent = 0  #: recordings appended whole (the saved file, read back, says how many it holds)

    def send(self, rrd: Path) -> None:
        """Append the job's recording file ``rrd`` (a regular file holding a recording) whole, or not at all."""
        import shutil

        from heli_cli.sinks.rerun_live import recording_ids
        from heli_cli.sinks.safe_read import open_binary

        recording_ids(Path(rrd))
        size = self.raw.stat().st_size
        try:
            with open_binary(rrd) as source, open(self.raw, "ab") as out:
                shutil.copyfileobj(source, out)
        except BaseException:  # a full disk, a Ctrl-C: the stream stays as it was before this recording
            os.truncate(self.raw, size)
            raise
        self.sent += 1

    def finish(self) -> Path | None:
        """``target`` written whole from what was appended, or None when nothing was; the temporary file is removed
        either way."""
        try:
            if self.raw.stat().st_size == 0:
                return None
            from heli_cli.sinks.files import atomic_path

            with atomic_path(self.target, key="--save") as tmp:
                done = subprocess.run([self.binary, "rrd", "merge", "-o", str(tmp), str(self.raw)], stdin=subprocess.DEVNULL,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=SAVE_TIMEOUT_S,
                                      **{k: v for k, v in quiet().items() if k == "env"})
                if done.returncode != 0:
                    last = (done.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
                    raise ViewError(f"--save: the stream could not be written to {self.target}: {last}")
            return self.target
        finally:
            self.raw.unlink(missing_ok=True)
            self.folder.rmdir()


def recording_of(job: Path) -> Path | None:
    """The job's ``recording.rrd``, made from its folder when the sweep left it to heli view; None when it has none
    (``rerun.enabled=false``, no time series, a failed job) or it cannot be made (a warning)."""
    from heli_cli.launch.recordings import make_recording, missing_recordings
    from heli_cli.sinks.run_folder import RECORDING

    target = job / RECORDING
    if target.is_symlink():
        typer.echo(f"heli: warning: {target} is a symlink: not shown", err=True)
        return None
    if target.is_file():
        return target
    if job not in missing_recordings(job):
        return None
    try:
        return make_recording(job)
    except Exception as exc:  # noqa: BLE001  a damaged folder: that run is not shown
        typer.echo(f"heli: warning: {job}: recording not made: {type(exc).__name__}: {exc}", err=True)
        return None


#: Why a stream stopped besides ``live_jobs.DONE`` and ``IDLE``: the viewer was closed.
CLOSED = "closed"


def stream(options: LiveOptions, sinks: list, viewer: subprocess.Popen | None) -> tuple[str, int | None]:
    """Send the sweep's jobs to every sink of ``sinks`` (a ``LiveStream``, a ``SavedStream``) as they finish until
    it stops; (why it stopped, jobs expected).

    A viewer that was closed stops the stream before the next send (a send to it would wait for its flush timeout).
    """
    from heli_cli.sinks.terminal import count_bar
    from heli_cli.tables.live_jobs import LiveJobs

    def ended() -> str | None:
        return CLOSED if viewer is not None and viewer.poll() is not None else None

    jobs = LiveJobs(options.sweep)
    with count_bar(jobs.total, "jobs streamed") as advance:  # no total: rich shows a bar without an end
        while True:
            for job in jobs.poll():
                if ended() is not None:
                    return ended(), jobs.total
                rrd = recording_of(job.folder)
                if rrd is not None:
                    for sink in sinks:
                        try:
                            sink.send(rrd)
                        except Exception as exc:  # noqa: BLE001  a damaged recording: that job is not shown
                            typer.echo(f"heli: warning: {rrd}: not sent: {type(exc).__name__}: {exc}", err=True)
                advance()
            reason = jobs.stop(options.idle) or ended()
            if reason is not None:
                return reason, jobs.total
            time.sleep(options.interval)


def run_live(options: LiveOptions) -> int:
    """Start the viewer (or only keep the stream, for ``--save``), stream the sweep, then wait for the viewer;
    the exit code."""
    from heli_cli.cli.common import fail
    from heli_cli.sinks.rerun_live import LiveStream

    if options.save is None and not options.web and not has_display():
        fail("no display; use --web, or --save FILE.rrd")
    try:
        binary = rerun_binary()
    except ViewError as exc:
        fail(str(exc))
    signal.signal(signal.SIGTERM, interrupt)  # a terminated heli view must not leave its servers running
    viewer = saved = None
    sinks: list = []
    reason, code = "interrupted", 130
    try:
        if options.web or options.save is None:
            grpc_port = free_port()
            web_port = (options.port or free_port()) if options.web else None
            viewer = subprocess.Popen(viewer_server_command(binary, grpc_port, web_port), stdin=subprocess.DEVNULL, **quiet())
            if not wait_port(grpc_port, START_TIMEOUT_S, viewer):
                fail(f"the viewer did not listen on {LOOPBACK}:{grpc_port} within {START_TIMEOUT_S:g} s", code=1)
            if web_port is not None:
                if not wait_http(f"http://{LOOPBACK}:{web_port}/", options.timeout, viewer):
                    fail(f"the web viewer did not answer on {LOOPBACK}:{web_port} within {options.timeout:g} s", code=1)
                typer.echo(web_url(web_port, grpc_port))
                typer.echo("serving on 127.0.0.1 only; Ctrl-C to stop", err=True)
            sinks.append(LiveStream([grpc_port]))
        if options.save is not None:
            saved = SavedStream(binary, options.save)
            sinks.append(saved)
        typer.echo(f"streaming the jobs of {options.sweep} as they finish; Ctrl-C to stop", err=True)
        reason, total = stream(options, sinks, viewer)
        sent, of = sinks[0].sent, f" of {total}" if total is not None else ""
        if reason == "done":
            typer.echo(f"the sweep is finished: {sent} recording(s) streamed{of}", err=True)
            code = 0
        elif reason == "idle":
            typer.echo(f"no job running and none finished for {options.idle:g} s: stopped streaming "
                       f"({sent} recording(s){of})", err=True)
            code = 1
        else:
            typer.echo(f"the viewer was closed: stopped streaming ({sent} recording(s){of})", err=True)
            code = 0
    except KeyboardInterrupt:
        reason, code = "interrupted", 130
    except typer.Exit:  # a server that did not start: none is left running
        if viewer is not None:
            stop(viewer)
        raise
    finally:
        if saved is not None:
            _finish_saving(saved, viewer)
    if viewer is None or reason == "interrupted":
        if viewer is not None:
            stop(viewer)
        return code
    if viewer.poll() is None:
        typer.echo("the viewer stays open; close it or press Ctrl-C to end", err=True)
    try:
        return viewer.wait() or code
    except KeyboardInterrupt:
        stop(viewer)
        return 130


def _finish_saving(saved: SavedStream, viewer: subprocess.Popen | None) -> None:
    """The saved stream written whole (what was streamed, also after a Ctrl-C), then a line saying so."""
    try:
        written = saved.finish()
    except (ViewError, OSError, subprocess.TimeoutExpired) as exc:
        if viewer is not None:
            stop(viewer)
        from heli_cli.cli.common import fail

        fail(str(exc) if isinstance(exc, ViewError) else f"--save: {saved.target} not written: {exc}", code=1)
    if written is not None:
        from rerun.chunk import RrdReader

        typer.echo(f"wrote {written}: {len(RrdReader(written).recordings())} job recording(s)", err=True)
    else:
        typer.echo(f"no job was streamed: {saved.target} not written", err=True)
