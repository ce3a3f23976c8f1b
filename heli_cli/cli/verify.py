"""`heli verify RUN_DIR`: rerun a recorded run from its snapshot and say whether it matches."""

from __future__ import annotations

from pathlib import Path

import typer

from heli_cli.sinks.run_folder import CONFIG_SNAPSHOT, METRICS

#: Differences printed per run (the rest is counted).
SHOWN = 20


def verify(run_dirs: list[Path] = typer.Argument(..., help=f"Run folders (with {CONFIG_SNAPSHOT} and {METRICS}).")) -> None:
    """Rerun recorded runs from their config snapshots; exit 1 if any recorded artefact differs bit for bit.

    A folder that is not a readable run record (no or malformed metrics.json, a snapshot that does
    not load or resolve now) is refused before anything runs: one line, exit 2.
    """
    from heli_cli.cli.common import fail
    from heli_cli.launch.verify import Unverifiable, compare, load_record, load_snapshot

    prepared = []
    for run_dir in run_dirs:
        for needed in (run_dir / CONFIG_SNAPSHOT, run_dir / METRICS):
            if not needed.exists():  # one that is there but not a regular file: load_* say what it is
                fail(f"{run_dir}: not a finished run folder (missing {needed.relative_to(run_dir)})")
        try:
            prepared.append((run_dir, load_record(run_dir), load_snapshot(run_dir)))
        except Unverifiable as exc:
            fail(str(exc))
    mismatched = 0
    for run_dir, recorded, cfg in prepared:
        result = compare(run_dir, recorded, cfg)
        if result.matches:
            typer.echo(f"{run_dir}: matches ({', '.join(result.compared)} bit for bit)")
            continue
        mismatched += 1
        typer.echo(f"{run_dir}: DIFFERS")
        if not result.config_hash_matches:
            typer.echo("  config hash differs from the one recorded")
        for line in result.differences[:SHOWN]:
            typer.echo(f"  {line}")
        if len(result.differences) > SHOWN:
            typer.echo(f"  ... and {len(result.differences) - SHOWN} more")
    if mismatched:
        raise typer.Exit(1)
