"""The table of one sweep: ``metrics.parquet`` and ``metrics.csv`` in its folder.

Written by the CLI after every multirun (whatever the jobs' outcome), by the
Hydra callback at the end of a sweep, and again by ``heli table SWEEP --save``.
It is always rebuilt from the job folders, never edited in place.
"""

from __future__ import annotations

from pathlib import Path

from heli_cli.sinks.run_folder import TABLE_NAMES
from heli_cli.tables import export
from heli_cli.tables.collect import collect


def write_sweep_table(sweep_dir: str | Path):
    """Collect the sweep's job folders and write its two table files; returns the table."""
    sweep_dir = Path(sweep_dir)
    table = collect([sweep_dir])
    for name in TABLE_NAMES:
        export.write(table, sweep_dir / name, export.format_for(name, None))
    return table
