"""Job recordings of a long sweep: made on request (``heli view``), not while the sweep runs.

The rule: a sweep of more than ``SWEEP_RECORDINGS_MAX`` jobs (``heli run -m``
sets the count in every job, ``environment.JOBS_ENV``) writes no ``recording.rrd``
in its single-run jobs, though ``rerun.enabled`` is true; everything else in the
folder is as in any job. A recording costs about as much CPU as the simulation
it shows, and more lines than this are not readable side by
side anyway. ``heli view`` makes a job's recording from its folder when asked
to show it: the same series (from ``timeseries.parquet``), config text, limits
and metrics. A Monte Carlo study keeps its recording (its percentile bands are
not in the folder), and so does a job whose time series is off.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

from heli_cli.environment import JOBS_ENV

#: The longest sweep whose jobs write their recordings as they run (the batched launcher's
#: ``comparison.rrd`` of all the runs follows the same limit).
SWEEP_RECORDINGS_MAX = 32


def sweep_jobs() -> int:
    """The number of jobs of the sweep this job belongs to (``JOBS_ENV``), 0 when not set."""
    try:
        return int(os.environ.get(JOBS_ENV, "") or 0)
    except ValueError:
        return 0


def on_request(plan) -> bool:
    """Whether this sweep job's recording is left to ``heli view`` (the rule above)."""
    return (plan is not None and plan.study is None and plan.output.recording is not None and plan.output.timeseries
            and sweep_jobs() > SWEEP_RECORDINGS_MAX)


def without_recording(plan):
    """The plan with its recording off (``on_request``)."""
    return dataclasses.replace(plan, output=dataclasses.replace(plan.output, recording=None))


def missing_recordings(folder: Path) -> list[Path]:
    """The job folders in ``folder`` (itself, or the jobs of a sweep) whose recording can be made on request:
    a finished single run, ``rerun.enabled`` in its config snapshot, a time series and no ``recording.rrd``."""
    from heli_cli.sim.trajectory import STATUSES
    from heli_cli.sinks.run_folder import RECORDING, TIMESERIES, is_job, job_number, read_metrics, snapshot_config

    folder = Path(folder)
    jobs = [folder] if is_job(folder) else sorted((p for p in folder.iterdir() if p.is_dir() and job_number(p) is not None),
                                                  key=job_number)
    wanted = []
    for job in jobs:
        if (job / RECORDING).exists() or not (job / TIMESERIES).is_file() or job.is_symlink():
            continue
        rerun = snapshot_config(job).get("rerun")
        if isinstance(rerun, dict) and rerun.get("enabled") is True and read_metrics(job).get("status") in STATUSES:
            wanted.append(job)
    return wanted


def make_recording(job: Path) -> Path:
    """Write ``job/recording.rrd`` from the job's folder: what the run would have written."""
    from heli_cli.config.plan import build_plan
    from heli_cli.sim.trajectory import Trajectory
    from heli_cli.sinks.rerun_sink import write_run_recording
    from heli_cli.sinks.run_folder import load_config_snapshot, read_metrics, read_timeseries

    plan = build_plan(load_config_snapshot(job))
    payload = read_metrics(job)
    traj = Trajectory.from_pandas(read_timeseries(job), status=payload["status"])
    return write_run_recording(plan.output.recording, plan.experiment.loop.saturation, job, traj,
                               list(payload.get("overrides") or []), payload.get("metrics") or {})
