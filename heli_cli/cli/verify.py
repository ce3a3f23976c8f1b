"""`heli verify RUN_DIR`: rerun a recorded run from its snapshot and say whether it matches."""

from __future__ import annotations

from pathlib import Path

import typer


def verify(run_dirs: list[Path] = typer.Argument(..., help="Run folders (with .hydra/config.yaml and metrics.json).")) -> None:
    """Rerun recorded runs from their config snapshots; exit 1 if any result differs bit for bit."""
    from heli_cli.cli.app import fail
    from heli_cli.reproduce import verify_run

    for run_dir in run_dirs:
        for needed in (run_dir / ".hydra" / "config.yaml", run_dir / "metrics.json"):
            if not needed.is_file():
                fail(f"{run_dir}: not a finished run folder (missing {needed.relative_to(run_dir)})")
    mismatched = 0
    for run_dir in run_dirs:
        result = verify_run(run_dir)
        if result.matches:
            typer.echo(f"{run_dir}: matches (metrics and every time series bit for bit)")
            continue
        mismatched += 1
        typer.echo(f"{run_dir}: DIFFERS")
        if not result.config_hash_matches:
            typer.echo("  config hash differs from the one recorded")
        for line in result.differences[:20]:
            typer.echo(f"  {line}")
    if mismatched:
        raise typer.Exit(1)
