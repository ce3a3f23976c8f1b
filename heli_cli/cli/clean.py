"""``heli clean PATH``: drop recordings and/or time series of finished runs, or prune failed runs."""

from __future__ import annotations

from pathlib import Path

import typer


def _shown(path: Path) -> str:
    try:
        return str(path.absolute().relative_to(Path.cwd()))
    except ValueError:
        return str(path.absolute())


def clean(
    path: Path = typer.Argument(..., help="A run folder, a sweep folder or a folder holding them (e.g. outputs)."),
    recordings: bool = typer.Option(False, "--recordings", help="Remove recording.rrd of finished runs."),
    timeseries: bool = typer.Option(False, "--timeseries", help="Remove timeseries.parquet (and a study's "
                                    "mc_worst_timeseries.parquet) of finished runs."),
    failed: bool = typer.Option(False, "--failed", help="Remove runs whose status is error or interrupted, "
                                "whole (a sweep's table is rebuilt: they become missing rows, --resume reruns them)."),
    dry_run: bool = typer.Option(False, "--dry-run", "-n", help="List what would be removed, with sizes; remove nothing."),
    yes: bool = typer.Option(False, "--yes", "-y", help="Remove without asking (needed when stdin is not a terminal)."),
) -> None:
    """Free disk space under PATH: only heli's own files of finished runs, never outside PATH, never under a running heli."""
    import sys

    from heli_cli.cli.common import fail
    from heli_cli.tables.clean import CleanError, apply, human, plan_clean, total_size

    if not (recordings or timeseries or failed):
        fail("clean: say what to remove: --recordings, --timeseries and/or --failed (with --dry-run first to see it)")
    try:
        plan = plan_clean(path, recordings, timeseries, failed)
    except CleanError as exc:
        fail(str(exc))
    for note in plan.kept:
        typer.echo(f"heli: note: {note}", err=True)
    if not plan.files:
        typer.echo(f"nothing to remove under {path}")
        return
    for item in plan.files:
        typer.echo(f"{human(item.size):>9}  {_shown(item.path)}  ({item.why})")
    total = f"{len(plan.files)} file(s), {human(plan.size)} ({plan.size} bytes)"
    tables = "".join(f"; rebuilds the table of {_shown(s)}" for s in plan.sweeps)
    if dry_run:
        typer.echo(f"would remove {total}{tables}")
        return
    if not yes:
        if not sys.stdin.isatty():
            fail(f"--yes: nothing removed; give --yes to remove the {total} listed above")
        if not typer.confirm(f"remove {total}?", default=False):  # a declined prompt is an answer, not an error
            typer.echo("nothing removed")
            return
    try:
        result = apply(plan)
    except CleanError as exc:  # a heli started on one of the folders since they were listed
        fail(str(exc))
    for note in result.skipped:
        typer.echo(f"heli: warning: {note}", err=True)
    shown_tables = "".join(f"; rebuilt the table of {_shown(s)}" for s in result.tables)
    freed = total_size(result.removed)
    typer.echo(f"removed {len(result.removed)} file(s), {human(freed)} ({freed} bytes){shown_tables}")
    if result.skipped:
        raise typer.Exit(1)
