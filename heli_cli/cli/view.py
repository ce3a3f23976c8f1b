"""``heli view``: open run recordings in one Rerun viewer (native, or web on 127.0.0.1).

A path is a run folder, a sweep folder (every run in it) or ``.rrd`` files;
with no path, the latest run or sweep under ``./outputs``. ``--live`` streams a
running sweep's jobs as they finish (``cli/view_live.py``). The viewer is the
``rerun`` binary that ships in the rerun-sdk wheel, so it works offline; it is
located without importing rerun (a slow import).
"""

from __future__ import annotations

import os
import signal
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import typer

from heli_cli.cli.common import natural
from heli_cli.cli.viewer_process import (LOOPBACK, ViewError, check_port, free_port, has_display, interrupt, quiet,
                                         rerun_binary, stop, viewer_command, wait_http, web_url)
from heli_cli.overrides import label
from heli_cli.sinks.run_folder import COMPARISON, RECORDING, TIMESERIES
from heli_cli.sinks.terminal import count_bar

@dataclass(frozen=True)
class Recording:
    path: Path
    name: str


def _overrides_of(run_dir: Path) -> list[str] | None:
    from heli_cli.sinks.run_folder import OVERRIDES_SNAPSHOT, load_yaml, read_metrics

    overrides = read_metrics(run_dir).get("overrides")  # a damaged file only costs the name
    if isinstance(overrides, list):
        return [str(o) for o in overrides]
    recorded = load_yaml(run_dir / OVERRIDES_SNAPSHOT)  # None when absent or broken: that only costs the name
    return [str(o) for o in recorded] if isinstance(recorded, list) else None


def name_of(rrd: Path) -> str:
    """A recording's name: its run's overrides (metrics.json or .hydra/overrides.yaml), else the file's stem."""
    overrides = _overrides_of(rrd.parent)
    return label(overrides) if overrides is not None else rrd.stem


def _latest(outputs: Path) -> Path:
    """The newest run folder or sweep folder under ``outputs`` (names are <date>/<time>)."""
    candidates = []
    for kind in ("runs", "sweeps"):
        for folder in (outputs / kind).glob("*/*"):
            if folder.is_dir():
                candidates.append(((folder.parent.name, folder.name), folder))
    if not candidates:
        raise ViewError(f"no runs under {outputs}/ (run `heli run case=1` first, or give a path)")
    return max(candidates)[1]


def collect_recordings(paths: list[Path], outputs: Path = Path("outputs")) -> list[Recording]:
    """Every recording the paths name, in order, each named by its run's overrides."""
    if not paths:
        paths = [_latest(outputs)]
    found: list[Recording] = []
    for path in paths:
        if path.is_file():
            if path.suffix != ".rrd":
                raise ViewError(f"{path}: not a .rrd recording")
            files = [path]
        elif path.is_dir():
            own = path / RECORDING
            files = [own] if own.is_file() else sorted(path.rglob("*.rrd"), key=natural)
            files = [f for f in files if not f.name.startswith(".") and f.name != COMPARISON]  # temporaries, overlays
            if not files:
                raise ViewError(f"{path}: no recordings found (runs write {RECORDING} unless rerun.enabled=false)")
        else:
            raise ViewError(f"{path}: no such file or folder")
        found += [Recording(f, name_of(f)) for f in files]
    return found


def refuse_links(jobs: list[Path]) -> None:
    """Raise ViewError if a job's recording to be made is a symlink: heli writes nothing through one."""
    for job in jobs:
        target = job / RECORDING
        if target.is_symlink():
            raise ViewError(f"{target} is a symlink (to {os.readlink(target)}) where heli would make the recording; "
                            "heli does not write through a symlink: remove it, or view another run")


def why_missing(jobs: list[Path]) -> str:
    """Why these jobs have no ``recording.rrd``: a sweep of more than ``SWEEP_RECORDINGS_MAX`` jobs left it to heli
    view (each is a job of such a sweep), or it was removed (as ``heli clean --recordings`` does)."""
    from heli_cli.launch.recordings import SWEEP_RECORDINGS_MAX
    from heli_cli.sinks.run_folder import is_sweep, job_number

    sizes: dict[Path, int] = {}
    for parent in {job.parent for job in jobs}:
        sizes[parent] = sum(1 for p in parent.iterdir() if p.is_dir() and job_number(p) is not None) if is_sweep(parent) else 0
    left = [job for job in jobs if sizes[job.parent] > SWEEP_RECORDINGS_MAX]
    if len(left) == len(jobs):
        return f"a sweep of more than {SWEEP_RECORDINGS_MAX} jobs leaves them to heli view"
    removed = "its recording.rrd is not there" if len(jobs) == 1 else "their recording.rrd is not there"
    if left:
        return f"{removed}: removed, as by heli clean --recordings, or left by a sweep of more than {SWEEP_RECORDINGS_MAX} jobs"
    return f"{removed}, as after heli clean --recordings"


def make_recordings(jobs: list[Path]) -> int:
    """Write these jobs' recordings from their folders; returns how many were made.

    A bar shows on a terminal; a job whose recording cannot be made is a warning and is left out.
    """
    from heli_cli.launch.recordings import make_recording

    if not jobs:
        return 0
    what = "1 recording from the run's" if len(jobs) == 1 else f"{len(jobs)} recordings from the runs'"
    typer.echo(f"making {what} time series ({why_missing(jobs)})", err=True)
    made = 0
    with count_bar(len(jobs), "recordings") as advance:
        for job in jobs:
            try:
                make_recording(job)
                made += 1
            except Exception as exc:  # noqa: BLE001  a damaged folder: that run is not shown
                typer.echo(f"heli: warning: {job}: recording not made: {type(exc).__name__}: {exc}", err=True)
            advance()
    return made


def comparison_for(recordings: list[Recording], paths: list[Path]) -> Path | None:
    """With two or more runs that have time series, write a recording overlaying them.

    It goes into the sweep folder when one folder was given, else a temporary folder.
    """
    import tempfile

    from heli_cli.sim.trajectory import Trajectory

    runs = [(r.name, r.path.parent / TIMESERIES) for r in recordings]
    runs = [(name, series) for name, series in runs if series.is_file()]
    if len(runs) < 2:
        return None
    made = _made_by_the_sweep(paths, [series for _, series in runs])
    if made is not None:
        return made
    from heli_cli.sinks.rerun_compare import write_comparison
    from heli_cli.sinks.run_folder import read_timeseries

    readable = []
    for name, series in runs:
        try:
            readable.append((name, Trajectory.from_pandas(read_timeseries(series.parent))))
        except Exception as exc:  # a truncated or foreign file: that run is shown on its own only
            typer.echo(f"heli: warning: {series}: not readable ({type(exc).__name__}); left out of the comparison", err=True)
    if len(readable) < 2:
        return None
    # the sweep folder, unless a comparison is there already (heli replaces no file it did not make in this process)
    here = (len(paths) == 1 and paths[0].is_dir() and os.access(paths[0], os.W_OK)
            and not os.path.lexists(paths[0] / COMPARISON))  # lexists: a symlink counts, dangling or not
    folder = paths[0] if here else Path(tempfile.mkdtemp(prefix="heli-view-"))
    return write_comparison(folder / COMPARISON, readable)


def _made_by_the_sweep(paths: list[Path], series: list[Path]) -> Path | None:
    """The sweep folder's ``comparison.rrd`` when the batched launcher wrote it for these runs.

    That is: one sweep folder given, its comparison a Rerun file (``RRF`` magic) written after every
    run's time series (a run redone since, or a file of unknown origin, gets a fresh overlay).
    """
    if len(paths) != 1 or not paths[0].is_dir():
        return None
    from heli_cli.sinks.safe_read import Unreadable, open_binary

    target = paths[0] / COMPARISON
    try:
        with open_binary(target) as file:  # a regular file only: a FIFO would block the viewer's start
            if file.read(3) != b"RRF":
                return None
        made = target.stat().st_mtime_ns
        return target if all(s.stat().st_mtime_ns <= made for s in series) else None
    except (OSError, Unreadable):
        return None


def view(
    paths: list[Path] = typer.Argument(None, help="Run folders, sweep folders or .rrd files (default: the latest under ./outputs)."),
    web: bool = typer.Option(False, "--web", help="Serve the web viewer on 127.0.0.1 and print its URL."),
    port: Optional[str] = typer.Option(None, "--port", help="HTTP port of the web viewer, 1..65535 (default: a free port)."),
    timeout: float = typer.Option(30.0, "--timeout", help="Seconds to wait for the web viewer to answer."),
    live: bool = typer.Option(False, "--live", help="Stream a running sweep's jobs into the viewer as they finish; "
                                                    "ends when every job finished (or after --idle s without progress)."),
    save: Optional[Path] = typer.Option(None, "--save", help="With --live: write the stream to this new .rrd instead "
                                                             "of opening a native viewer (with --web: both)."),
    interval: float = typer.Option(1.0, "--interval", help="With --live: seconds between two polls of the sweep, 0.1..60."),
    idle: float = typer.Option(120.0, "--idle", help="With --live: stop streaming after this many seconds with no job "
                                                     "running and none finishing, 1..86400."),
) -> None:
    """Open recordings in one Rerun viewer, each named by its overrides (a sweep opens all its runs); with --live, a
    running sweep's jobs as they finish."""
    from heli_cli.cli.common import fail

    if live:
        from heli_cli.cli.view_live import LiveOptions, check_live, run_live

        try:
            options = LiveOptions(check_live(list(paths or []), save, interval, idle), web, check_port(port), timeout,
                                  save, interval, idle)
        except ViewError as exc:
            fail(str(exc))
        raise typer.Exit(run_live(options))
    if save is not None:
        fail("--save: only with --live (a finished run's recordings are in its folder already)")
    try:
        port = check_port(port)
        from heli_cli.launch.recordings import missing_recordings

        pending = [job for folder in (paths or [_latest(Path("outputs"))]) if folder.is_dir()
                   for job in missing_recordings(folder)]
        refuse_links(pending)
        if not pending:
            recordings = collect_recordings(list(paths or []))  # a bad path is named before the display
        if not web and not has_display():
            raise ViewError("no display; use --web")
        if pending:
            make_recordings(pending)
            recordings = collect_recordings(list(paths or []))
        binary = rerun_binary()
    except ViewError as exc:
        fail(str(exc))
    names = ", ".join(r.name for r in recordings)
    typer.echo(f"opening {len(recordings)} recording(s): {names}", err=True)
    files = [r.path for r in recordings]
    comparison = comparison_for(recordings, list(paths or []))
    if comparison is not None:
        typer.echo(f"and {comparison}, which overlays them in the Figure 2 panels", err=True)
        files = [comparison, *files]
    if not web:
        process = subprocess.Popen(viewer_command(files, binary=binary), **quiet())
        try:
            raise typer.Exit(process.wait())
        except KeyboardInterrupt:
            stop(process)
            raise typer.Exit(130)
    signal.signal(signal.SIGTERM, interrupt)  # a terminated heli view must not leave the viewer running
    web_port, grpc_port = port or free_port(), free_port()
    process = subprocess.Popen(viewer_command(files, web=True, web_port=web_port, grpc_port=grpc_port, binary=binary),
                               **quiet())
    try:
        if not wait_http(f"http://{LOOPBACK}:{web_port}/", timeout, process):
            stop(process)
            fail(f"the web viewer did not answer on {LOOPBACK}:{web_port} within {timeout:g} s", code=1)
        typer.echo(web_url(web_port, grpc_port))
        typer.echo("serving on 127.0.0.1 only; Ctrl-C to stop", err=True)
        code = process.wait()
        raise typer.Exit(code)
    except KeyboardInterrupt:
        stop(process)
        raise typer.Exit(130)
