"""The seam between the batched launcher and heli's task: a job's plan and simulation, computed ahead.

The batched launcher (``heli_cli.launch.batched``) builds a job's run plan and
simulates it in a batch before Hydra's ``run_job`` calls heli's task for that
job. It leaves them here, keyed by the job's absolute run folder; the task
takes them (``take``) instead of building and simulating again. A job with
nothing here runs as it always did. One process, one sweep at a time: the
launcher clears what it left (``clear``) when it ends, whatever happened.
"""

from __future__ import annotations

import os
from dataclasses import dataclass


@dataclass(frozen=True)
class Handed:
    plan: object  #: the job's RunPlan (``config.plan.build_plan`` of its config)
    result: tuple | None  #: ``(trajectory, metrics)`` of ``Experiment.run``, or None to simulate in the task
    defer: object = None  #: takes the writing of the job's files to another thread (``launch.job.execute``), or None


_HANDED: dict[str, Handed] = {}


def _key(run_dir) -> str:
    return os.path.abspath(str(run_dir))


def hand(run_dir, plan, result: tuple | None = None, defer=None) -> None:
    _HANDED[_key(run_dir)] = Handed(plan, result, defer)


def take(run_dir) -> Handed | None:
    """What the launcher left for this job folder (once), or None."""
    return _HANDED.pop(_key(run_dir), None)


def clear() -> None:
    _HANDED.clear()
