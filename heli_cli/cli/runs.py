"""``heli runs``: the runs and sweeps under ``outputs/``, newest first."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def runs(
    root: Path = typer.Argument(Path("outputs"), help="Folder to look in."),
    limit: int = typer.Option(20, "--limit", "-n", help="Show at most this many entries (0: all)."),
    plain: Optional[bool] = typer.Option(None, "--plain/--rich", help="Plain text columns [default: plain unless stdout is a terminal]."),
) -> None:
    """List runs and sweeps, newest first: time, status, name and tags, overrides, headline metrics (pitch/yaw)."""
    import sys

    from heli_cli.cli.common import fail
    from heli_cli.tables.listing import headers, list_entries

    if not root.is_dir():
        fail(f"ROOT: no such folder: {root}")
    if limit < 0:
        fail(f"--limit: must be >= 0, got {limit}")
    entries = list_entries(root)
    if not entries:
        typer.echo(f"no runs or sweeps under {root}", err=True)
        return
    shown = entries[:limit] if limit else entries
    labels = any(e.labelled for e in shown)
    rows = [e.cells(labels) for e in shown]
    header_row = headers(labels)
    if plain is None:
        plain = not sys.stdout.isatty()
    if plain:
        from tabulate import tabulate

        typer.echo(tabulate(rows, headers=header_row, tablefmt="plain", disable_numparse=True))
    else:
        from rich.console import Console
        from rich.markup import escape
        from rich.table import Table

        table = Table(title=f"runs and sweeps under {escape(str(root))}", caption=f"{len(shown)} of {len(entries)}")
        for header in header_row:
            table.add_column(header, justify="right" if header.startswith(("rmse", "max", "time out", "sat")) else "left",
                             overflow="fold")
        for row in rows:
            table.add_row(*(escape(c) for c in row))
        Console().print(table)
    if limit and len(entries) > limit:
        typer.echo(f"({len(entries) - limit} older not shown; --limit 0 shows all)", err=True)
