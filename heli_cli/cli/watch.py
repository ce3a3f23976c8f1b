"""``heli watch SWEEP``: a live view of a running sweep (rich), one static table off a terminal."""

from __future__ import annotations

from pathlib import Path

import typer


def watch(
    sweep: Path = typer.Argument(..., help="The sweep folder (it holds multirun.yaml)."),
    metric: str = typer.Option("rmse_z1_1", "--metric", help="The metric of the best and worst rows (smallest first)."),
    rows: int = typer.Option(3, "--rows", help="How many best and worst rows, 1..50."),
    interval: float = typer.Option(1.0, "--interval", help="Seconds between two readings of the folder, 0.1..60."),
    idle: float = typer.Option(120.0, "--idle", help="Stop after this many seconds with no job running and nothing "
                                                     "finishing (a sweep that died), 1..86400."),
) -> None:
    """Watch a sweep: done, running, stale, failed and missing jobs, the rate, the time left, and the best and worst
    rows of --metric so far. Ends when every job finished, after --idle seconds without progress, or on Ctrl-C."""
    import sys
    import time

    from heli_cli.cli.common import fail
    from heli_cli.sinks.run_folder import is_sweep
    from heli_cli.tables.progress import SweepWatch

    if not sweep.is_dir() or not is_sweep(sweep):
        fail(f"SWEEP: not a sweep folder (no multirun.yaml): {sweep}")
    if not 1 <= rows <= 50:
        fail(f"--rows: must be in 1..50, got {rows}")
    if not 0.1 <= interval <= 60:
        fail(f"--interval: must be in 0.1..60 seconds, got {interval}")
    if not 1 <= idle <= 86400:
        fail(f"--idle: must be in 1..86400 seconds, got {idle}")
    watcher = SweepWatch(sweep, metric, rows)
    if not sys.stdout.isatty():
        from rich.console import Console

        Console().print(_view(sweep, metric, watcher.read()))
        return
    from rich.live import Live

    progress = watcher.read()
    quiet_since, finished = time.monotonic(), progress.finished
    try:
        with Live(_view(sweep, metric, progress), auto_refresh=False, transient=False) as live:
            while not progress.complete:
                time.sleep(interval)
                progress = watcher.read()
                live.update(_view(sweep, metric, progress), refresh=True)
                if progress.finished != finished or progress.counts["running"]:
                    quiet_since, finished = time.monotonic(), progress.finished
                elif time.monotonic() - quiet_since > idle:
                    typer.echo(f"no job running and none finished for {idle:g} s: the sweep is not progressing", err=True)
                    raise typer.Exit(1)
    except KeyboardInterrupt:
        raise typer.Exit(130) from None


def _duration(seconds: float) -> str:
    import math

    if math.isnan(seconds):
        return "-"
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"


def _view(sweep: Path, metric: str, progress):
    """The sweep's counts, rate and time left, then its best and worst rows of ``metric``."""
    import math

    from rich.console import Group
    from rich.markup import escape
    from rich.table import Table

    from heli_cli.tables.progress import KINDS

    counts = Table(title=f"sweep {escape(str(sweep))}", show_header=True)
    for kind in (*KINDS, "total", "rate [jobs/s]", "elapsed", "time left"):
        counts.add_column(kind, justify="right", no_wrap=True)
    rate = progress.rate
    counts.add_row(*(str(progress.counts[k]) for k in KINDS), str(progress.total),
                   "-" if math.isnan(rate) else f"{rate:.3g}", _duration(progress.elapsed_s),
                   _duration(progress.time_left_s))
    parts = [counts]
    for title, found in ((f"best {metric} (smallest)", progress.best), (f"worst {metric} (largest)", progress.worst)):
        if not found:
            continue
        table = Table(title=escape(title))
        table.add_column("job", justify="right", no_wrap=True)
        table.add_column(escape(metric), justify="right", no_wrap=True)
        table.add_column("overrides", overflow="ellipsis", no_wrap=True)
        for row in found:
            table.add_row("-" if row.job is None else str(row.job), f"{row.value:.4g}", escape(row.overrides))
        parts.append(table)
    if not progress.best and not progress.complete:
        parts.append(f"no finished job has {escape(metric)} yet")
    return Group(*parts)
