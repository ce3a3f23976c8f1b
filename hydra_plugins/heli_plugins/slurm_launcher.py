"""heli's Slurm launcher (``hydra/launcher=slurm``): a sweep's jobs grouped into Slurm array tasks.

Hydra's submitit launcher makes one array task per job: a 10 000-job sweep is
10 000 tasks, beyond Slurm's default ``MaxArraySize`` (1001), each paying a
Python start-up for a simulation of a fraction of a second. This launcher hands
each task ``jobs_per_task`` consecutive jobs, which the task runs on heli's
batched path (``heli_cli.launch.batched.run_jobs``: the job folders exactly as
any launcher writes them, the kernel's simulations batched on the task's CPUs).

``jobs_per_task: null`` (the default) chooses ``ceil(jobs / TARGET_TASKS)``: a
sweep of up to 256 jobs gets a task per job, 600 jobs 200 tasks of 3, 10 000
jobs 250 tasks of 40. A task that fails or is cancelled marks only its own jobs:
they come back as failed JobReturns, the other tasks' results stand, and the
sweep table shows its jobs as ``missing`` or ``interrupted``.
"""


import logging
import math
from pathlib import Path
from typing import Any, Optional, Sequence

from hydra.core.singleton import Singleton
from hydra.core.utils import JobReturn, JobStatus, setup_globals
from hydra_plugins.hydra_submitit_launcher.submitit_launcher import SlurmLauncher

log = logging.getLogger(__name__)

#: Array tasks a sweep is split into at most when ``jobs_per_task`` is null.
TARGET_TASKS = 256
#: Slurm's default MaxArraySize is 1001 (indices 0..1000).
MAX_ARRAY_TASKS = 1000


def group_size(jobs: int, jobs_per_task: int | None) -> int:
    """Jobs per array task: the given number, or ``ceil(jobs / TARGET_TASKS)``; never more tasks than MAX_ARRAY_TASKS."""
    size = int(jobs_per_task) if jobs_per_task else math.ceil(jobs / TARGET_TASKS)
    return max(1, size, math.ceil(jobs / MAX_ARRAY_TASKS))


#: submitit's name of the cluster this launcher submits to (its parameters are prefixed with it).
CLUSTER = "slurm"


class GroupedSlurmLauncher(SlurmLauncher):
    def __init__(self, jobs_per_task: Optional[int] = None, **params: Any) -> None:
        super().__init__(**params)
        self.jobs_per_task = jobs_per_task

    def run_group(self, job_overrides: list, first_job: int, singleton_state: dict) -> list:
        """One array task: its jobs on the batched path, in order (runs on the Slurm node)."""
        from heli_cli.launch.batched import run_jobs

        Singleton.set_state(singleton_state)
        setup_globals()
        return run_jobs(self.hydra_context, self.task_function, self.config, job_overrides, first_job)

    def slurm_executor(self):
        """submitit's Slurm executor with this launcher's parameters (as Hydra's submitit launcher builds it).

        The parameters, resolved, are checked again as they reach the sbatch script: no control character in any
        field, no sbatch option that moves the job's files (``config.guard.check_launcher_fields``).
        """
        import submitit
        from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf
        from omegaconf import OmegaConf

        from heli_cli.config.guard import check_launcher_fields

        check_launcher_fields(self.params)

        init = {"folder": self.params["submitit_folder"]}
        init.update({f"{CLUSTER}_{k}": v for k, v in self.params.items() if k in {"max_num_timeout"}})
        executor = submitit.AutoExecutor(cluster=CLUSTER, **init)
        base = set(OmegaConf.structured(BaseQueueConf).keys())
        executor.update_parameters(**{k if k in base else f"{CLUSTER}_{k}": v for k, v in self.params.items()
                                      if k not in {"max_num_timeout", "submitit_folder"}})
        return executor

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        assert self.config is not None and len(job_overrides) > 0
        size = group_size(len(job_overrides), self.jobs_per_task)
        groups = [([list(o) for o in job_overrides[i:i + size]], initial_job_idx + i, Singleton.get_state())
                  for i in range(0, len(job_overrides), size)]
        Path(str(self.config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
        log.info(f"Submitit 'slurm': {len(job_overrides)} jobs in {len(groups)} array tasks of up to {size}")
        tasks = self.slurm_executor().map_array(self.run_group, *zip(*groups))
        returns: list[JobReturn] = []
        for (overrides, _, _), task in zip(groups, tasks):
            try:
                returns.extend(task.results()[0])
            except Exception as exc:  # failed or cancelled: its own jobs only
                for _ in overrides:
                    failed = JobReturn()
                    failed.status, failed.return_value = JobStatus.FAILED, exc
                    returns.append(failed)
        return returns
