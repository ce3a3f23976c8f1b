"""What a launcher hands heli's task beside the config: a job's plan (and simulation) computed ahead.

The batched launcher (``heli_cli.launch.batched``) builds a job's run plan and
simulates it in a batch; ``heli run`` (``task.SingleRun``) builds the plan while
it checks the arguments. Either calls Hydra's ``run_job`` with the task bound to
a ``Handed`` (``functools.partial(run_job, handed=...)``), so the task neither
builds nor simulates again. Nothing is kept between jobs: the value travels with
the call.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Handed:
    plan: object  #: the job's RunPlan (``config.plan.build_plan`` of its config)
    result: tuple | None  #: ``(trajectory, metrics)`` of ``Experiment.run``, or None to simulate in the task
    defer: object = None  #: takes the writing of the job's files to another thread (``launch.job.execute``), or None
