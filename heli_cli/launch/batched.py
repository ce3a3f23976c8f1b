"""Run a group of sweep jobs on the batched path: the work of heli's ``hydra/launcher=batched``.

``run_jobs`` takes what a Hydra launcher gets (the sweep's config, the jobs'
override lists, the first job's number) and returns Hydra's ``JobReturn`` list,
so the local launcher plugin (``hydra_plugins/heli_plugins``) and a
Slurm task that runs several jobs can both call it. For each job, in order:

1. its sweep config (``SweepComposer``: Hydra's ``load_sweep_config``, composed
   once per set of group choices) and its run plan (``build_plan``);
2. if the compiled kernel can take the plan (``kernel_can_take``), its
   simulation and metrics, in a batch of the next jobs on every core
   (``sim.batch.iter_batch`` on a background thread, ``window`` jobs ahead);
3. Hydra's own ``run_job`` with heli's task, which finds the plan and the result
   (``launch.handoff``) and writes the folder exactly as for any launcher:
   ``.hydra/`` snapshot, recording, time series, ``metrics.json`` last.

Folders are written in job order by this thread only. Everything else (a plan
that does not build, a Monte Carlo study, solve_ivp, the numpy backend, a
baseline controller, a digital loop, a simulation that raised in the batch)
takes the task's usual path in the same sweep, so its status and error are what
any launcher records. Memory is bounded by ``window`` jobs, not by the sweep.
A signal stops the batch: jobs simulated but not written have no folder (not
done; ``heli run --resume`` runs them).
"""

from __future__ import annotations

import logging
import os
import queue
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from heli_cli.launch import handoff

log = logging.getLogger(__name__)

#: Longest wait for one batched simulation [s] before the job falls back to the task's own path.
RESULT_TIMEOUT_S = 3600.0
#: How often a wait wakes up to look for a stopped batch [s].
POLL_S = 0.5


def kernel_can_take(plan) -> bool:
    """A single run on the compiled RK4 kernel (what ``sim.simulate.simulate`` would send there)."""
    if plan is None or plan.study is not None:
        return False
    experiment = plan.experiment
    solver, loop = experiment.solver, experiment.loop
    return (loop.digital is None and solver.method == "rk4" and solver.backend == "numba"
            and bool(loop.controller.compiled))


@dataclass
class _Job:
    num: int
    overrides: list[str]
    config: object  #: the sweep config (with ``hydra``), as the basic launcher hands it to ``run_job``
    run_dir: str
    plan: object = None
    result: object = None  #: (trajectory, metrics), or None: the task simulates
    done: threading.Event = field(default_factory=threading.Event)


class _Batcher:
    """A background thread that simulates groups of jobs with ``iter_batch`` and sets each job's result."""

    def __init__(self, threads: int | None):
        self.threads = threads
        self.todo: queue.Queue = queue.Queue()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._loop, name="heli-batched", daemon=True)
        self.thread.start()

    def submit(self, jobs: list[_Job]) -> None:
        self.todo.put(jobs)

    def close(self, timeout: float = 60.0) -> None:
        self.stop.set()
        self.todo.put(None)
        self.thread.join(timeout)

    def _loop(self) -> None:
        while True:
            jobs = self.todo.get()
            if jobs is None:
                return
            try:
                if not self.stop.is_set():
                    self._simulate(jobs)
            finally:
                for job in jobs:  # a job left without a result is simulated by the task
                    job.done.set()

    def _simulate(self, jobs: list[_Job]) -> None:
        from heli_cli.metrics.core import compute_metrics
        from heli_cli.sim.batch import iter_batch

        by_settings: dict = {}
        for job in jobs:  # iter_batch shares one SolverSettings per call
            by_settings.setdefault(job.plan.experiment.solver, []).append(job)
        for settings, group in by_settings.items():
            members = [(j.plan.experiment.loop, j.plan.experiment.initial_state) for j in group]

            def reduce(i, traj, group=group):
                e = group[i].plan.experiment
                return traj, compute_metrics(traj, e.settle_window, e.settle_tol)

            try:
                for i, result in iter_batch(members, settings, self.threads, reduce=reduce):
                    group[i].result = result
                    group[i].done.set()
                    if self.stop.is_set():
                        return
            except Exception:  # noqa: BLE001  the failing member (and any not finished) runs in the task, which records the error
                log.debug("batch simulation raised; its unfinished jobs run on the task's path", exc_info=True)


def _run_dir(config) -> str:
    """The job folder Hydra's ``run_job`` will make (``hydra.sweep.dir`` / ``hydra.sweep.subdir``)."""
    from omegaconf import OmegaConf

    return os.path.abspath(os.path.join(str(OmegaConf.select(config, "hydra.sweep.dir")),
                                        str(OmegaConf.select(config, "hydra.sweep.subdir"))))


def _already_done(job_config, run_dir: str) -> bool:
    """A resumed sweep's finished job: the task skips it, so it is not simulated again."""
    from heli_cli.launch.resume import ENV as RESUME_ENV

    if os.environ.get(RESUME_ENV) != "1" or not (Path(run_dir) / "metrics.json").exists():
        return False
    from heli_cli.launch.job import finished

    return finished(job_config, Path(run_dir)) is not None


def run_jobs(hydra_context, task_function, config, job_overrides: Sequence[Sequence[str]], initial_job_idx: int,
             window: int = 32, threads: int | None = None) -> list:
    """Run these jobs of the sweep ``config`` in order, simulating kernel jobs in batches; Hydra's JobReturns.

    ``window``: jobs prepared and simulated ahead of the one being written (memory
    grows with it, not with the sweep); ``threads``: cores for the batch (None:
    every core this process may use).
    """
    from hydra.core.utils import configure_log, run_job
    from omegaconf import open_dict

    from heli_cli.config.compose import SweepComposer
    from heli_cli.config.plan import build_plan

    composer = SweepComposer(hydra_context.config_loader, config)
    window = max(1, int(window))
    batcher = _Batcher(threads)
    pending: list[_Job] = []  # prepared, not yet written, in job order
    runs: list = []
    next_job = 0

    def prepare(k: int) -> _Job:
        num = initial_job_idx + k
        overrides = list(job_overrides[k])
        full, job_config = composer.sweep_config(overrides)
        with open_dict(full):
            full.hydra.job.id = num
            full.hydra.job.num = num
        job = _Job(num, overrides, full, _run_dir(full))
        try:
            job.plan = build_plan(job_config)
        except Exception:  # noqa: BLE001  the task builds it again and records the error as the job's status
            job.plan = None
        if not kernel_can_take(job.plan) or _already_done(job_config, job.run_dir):
            job.done.set()
        return job

    def fill() -> None:
        nonlocal next_job
        fresh = []
        while next_job < len(job_overrides) and len(pending) < 2 * window:
            job = prepare(next_job)
            next_job += 1
            pending.append(job)
            if not job.done.is_set():
                fresh.append(job)
        if fresh:
            batcher.submit(fresh)

    try:
        fill()
        while pending:
            job = pending.pop(0)
            if len(pending) < window:  # the next group simulates while this one is written
                fill()
            waited = 0.0
            while not job.done.wait(POLL_S):  # bounded, and a signal still reaches this thread
                waited += POLL_S
                if waited >= RESULT_TIMEOUT_S or not batcher.thread.is_alive():
                    break
            if job.plan is not None:
                handoff.hand(job.run_dir, job.plan, job.result)
            job.result = None
            log.info(f"\t#{job.num} : {' '.join(job.overrides)}")
            ret = run_job(hydra_context=hydra_context, task_function=task_function, config=job.config,
                          job_dir_key="hydra.sweep.dir", job_subdir_key="hydra.sweep.subdir")
            handoff.take(job.run_dir)  # not taken when the task skipped the job
            runs.append(ret)
            configure_log(config.hydra.hydra_logging, config.hydra.verbose)
    finally:
        batcher.close()
        handoff.clear()
    return runs
