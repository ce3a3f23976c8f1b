"""The table of one sweep: ``metrics.parquet`` and ``metrics.csv`` in its folder.

Written by the CLI after every multirun (whatever the jobs' outcome), by the
Hydra callback at the end of a sweep, and again by ``heli table SWEEP --save``.
It is always rebuilt from the job folders, never edited in place.
"""

from __future__ import annotations

import os
from pathlib import Path

from heli_cli.sinks.run_folder import TABLE_NAMES
from heli_cli.tables import export
from heli_cli.tables.collect import collect


class TableNotWritten(OSError):
    """A sweep table file that could not be written: its path and the system's reason, as one line; ``table``
    is the table collected (the jobs' results, which the folders still hold)."""

    def __init__(self, path: Path, exc: OSError, table):
        # pyarrow's OSError carries the errno and a long text of its own: the errno's name reads best
        reason = os.strerror(exc.errno) if exc.errno else (exc.strerror or str(exc).splitlines()[0])
        super().__init__(exc.errno, reason, str(path))
        self.path, self.table = Path(path), table

    def __str__(self) -> str:
        return f"{self.path} not written: {self.strerror}"


def write_sweep_table(sweep_dir: str | Path):
    """Collect the sweep's job folders and write its two table files; returns the table.

    Raises ``TableNotWritten`` for a file the system refused (a full disk, a size
    limit, a read-only folder); each file is written whole or not at all, and the
    job folders are only read.
    """
    sweep_dir = Path(sweep_dir)
    table = collect([sweep_dir])
    for name in TABLE_NAMES:
        try:
            export.write(table, sweep_dir / name, export.format_for(name, None))
        except OSError as exc:
            raise TableNotWritten(sweep_dir / name, exc, table) from exc
    return table
