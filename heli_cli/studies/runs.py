"""The finished jobs of a study's sweep, read back for figures and claims."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from heli_cli.sim.trajectory import STATUSES
from heli_cli.sinks.run_folder import has_timeseries, read_timeseries


@dataclass(frozen=True)
class Job:
    """One row of the sweep table with its recorded trajectory (``None`` when there is none)."""

    row: object  # pandas Series
    path: Path
    trajectory: object | None


def load_jobs(table) -> list[Job]:
    """Every row of ``table`` (heli_cli.tables.collect), with its ``timeseries.parquet`` read back
    and the run's own status and stopping time (the parquet file does not hold them).

    A job without a result, or whose file cannot be read (truncated, edited), has no trajectory."""
    from heli_cli.sim.trajectory import Trajectory

    jobs = []
    for _, row in table.iterrows():
        path = Path(str(row["path"]))
        traj = None
        if row.get("status") in STATUSES and has_timeseries(path):
            try:
                t_end = float(row.get("t_end"))
            except (TypeError, ValueError):
                t_end = math.nan
            try:
                traj = Trajectory.from_pandas(read_timeseries(path), status=str(row["status"]),
                                              t_end=t_end if math.isfinite(t_end) else None)
            except Exception:  # pyarrow's errors for a damaged file have their own types
                traj = None
        jobs.append(Job(row, path, traj))
    return jobs


def choice(row, key: str) -> str:
    """A config-group choice from a table row as the plain string Hydra uses (``1``, not ``"1"`` or 1.0)."""
    value = row.get(key)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return str(value).strip("'\"")
