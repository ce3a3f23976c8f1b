"""What ``heli run -m``'s check of a sweep hands its launch, as the task function Hydra hands on: ``CheckedSweep``.

``heli run -m`` checks every job before anything runs (``config.compose.check_overrides``):
it builds each job's experiment (and Monte Carlo study). Then Hydra composes the sweep,
the sweeper checks the jobs again and the launcher starts. ``CheckedSweep`` takes each
job as the check passes it (``checked``):

- it notes the job's override list, so heli's sweeper does not compose it a second
  time (``was_checked``);
- on the batched launcher, it keeps what the check built for the job (``CheckedPlan``:
  its experiment and study, with the job config as plain containers), for the first
  ``KEPT_PLANS`` jobs, so the launcher builds no job's plan a second time;
- with worker processes (``launch.workers``), it sends them the first
  ``EARLY_JOBS`` of those jobs that the compiled kernel takes, so they simulate on
  the other core while this process goes on. (On threads this gained nothing: the
  simulations' numpy steps wait for the GIL that the check holds.)

It is the sweep's task function itself (calling it runs ``task.run_job``), so Hydra
hands it to heli's sweeper and to the batched launcher, which find it there. The
launcher asks for a job's plan (``take``) with the job config it composed itself; it
gets it only if the two configs are equal, so the plan and the simulation are the ones
its own build would give, and it sends its other jobs to the same workers
(``workers``). What no job takes is dropped, its simulation cancelled, at ``close``.
Nothing crosses to other processes: pickled (a launcher that runs its jobs elsewhere:
joblib, submitit), it is ``run_job`` alone.
"""

from __future__ import annotations

import logging
from concurrent.futures import Future
from dataclasses import dataclass

log = logging.getLogger(__name__)

#: Simulations started before the launch at most: the batched launcher's own look-ahead (2 x its window of 8),
#: so memory stays what the launcher holds anyway.
EARLY_JOBS = 16
#: Sets of group choices whose composed config (with its ``hydra`` node) the check keeps for the launcher at most
#: (a pickle of about 28 kB each: 7 MB at most); the launcher composes the others itself.
KEPT_CONFIGS = 256
#: Jobs whose experiment the check keeps for the launcher at most (about 13 kB each, a seed's RBF centres most of
#: it: 13 MB at most); a longer sweep's later jobs are built again by the launcher, so memory stays flat beyond.
KEPT_PLANS = 1024


@dataclass(frozen=True)
class CheckedPlan:
    """What the check built for one job: ``config.plan.check_plan``'s experiment and study, and its early
    simulation, for the batched launcher's ``build_plan(built=...)``."""

    plain: dict  #: the job config as plain containers, as the check composed it
    experiment: object  #: its ``config.experiment.Experiment``
    study: object  #: its Monte Carlo ``StudySettings``, or None
    future: Future | None = None  #: its simulation (``(trajectory, metrics)``) on the workers, or None

    @property
    def built(self) -> tuple:
        """``(experiment, study)``: ``build_plan``'s ``built``."""
        return self.experiment, self.study

    def cancel(self) -> None:
        if self.future is not None:
            self.future.cancel()


class CheckedSweep:
    """The jobs a sweep's check passed, what it built for them and the simulations it started (see the module
    docstring); called, the task.

    ``workers``: the sweep's ``SimWorkers``, or None (then nothing is simulated
    early); ``simulate``: whether to start simulations (not on a resume, whose
    finished jobs are skipped, nor in a search, which samples its jobs as it runs);
    ``jobs``: how many at most; ``kept``: the most jobs whose plan is kept (None: ``KEPT_PLANS``).
    """

    def __init__(self, workers=None, simulate: bool = True, jobs: int = EARLY_JOBS, kept: int | None = None):
        self.workers = workers
        self.simulate = simulate and workers is not None
        self.jobs = jobs
        self.kept = KEPT_PLANS if kept is None else kept
        self.checked_jobs: set[tuple[str, ...]] = set()
        self.plans: dict[tuple[str, ...], CheckedPlan] = {}
        self.configs: dict[tuple, tuple[tuple, bytes]] = {}  #: per ``compose.composition_key``: (env, pickled config)
        self.started = 0  #: early simulations sent

    @property
    def ahead(self) -> CheckedSweep:
        """Itself: where heli's sweeper and the batched launcher look on the task function Hydra hands them for
        what the check passed and built (a plugin may not import this module: ``tests/test_layers.py``)."""
        return self

    def __call__(self, cfg, planned=None):
        from heli_cli.launch.task import run_job

        return run_job(cfg, planned)

    def __reduce__(self):
        return _run_job, ()

    def checked(self, job) -> None:
        """The check passed this job (a ``config.compose.CheckedJob``): note it; on the batched launcher keep what
        the check built for it (one of the first ``kept``), and start its simulation if it is one of the first
        ``jobs`` that the kernel takes. Never raises: a job whose plan is not kept is built by the launcher."""
        key = tuple(job.overrides)
        self.checked_jobs.add(key)
        if (job.plain is None or len(self.plans) >= self.kept or key in self.plans
                or not job.launcher.endswith("BatchedLauncher")):
            return
        future = None
        if self.simulate and self.started < self.jobs:
            try:
                from heli_cli.launch.batched import kernel_takes_experiment

                if kernel_takes_experiment(job.experiment, job.study):
                    future = self.workers.submit(job.experiment)
                    self.started += 1
            except Exception:  # noqa: BLE001  (e.g. no thread could be started): the launcher simulates it
                log.debug("no early simulation for %s", key, exc_info=True)
        self.plans[key] = CheckedPlan(job.plain, job.experiment, job.study, future)

    def keep(self, key: tuple, env: tuple, config: bytes) -> None:
        """Hydra's config that the check composed with ``key`` (``config.compose.composition_key``), pickled, and the
        values ``env`` of its ``hydra.job.env_copy`` variables then; one of the first ``KEPT_CONFIGS``."""
        if len(self.configs) < KEPT_CONFIGS:
            self.configs[key] = (env, config)

    def composed(self, key: tuple) -> bytes | None:
        """The pickled config the check composed with this same ``key`` in this same environment, or None."""
        import os

        env, config = self.configs.get(key, ((), None))
        return config if all(os.environ.get(name) == value for name, value in env) else None

    def was_checked(self, overrides) -> bool:
        """Whether the check passed this override list (the sweeper then need not compose it again)."""
        return tuple(overrides) in self.checked_jobs

    def has(self, overrides) -> bool:
        """Whether the check kept a plan for this override list (and no job took it yet)."""
        return tuple(overrides) in self.plans

    def take(self, overrides, plain: dict | None) -> CheckedPlan | None:
        """What the check built for this job, if it built it from this same job config (``plain``); else None (and
        a simulation started for another config is cancelled)."""
        entry = self.plans.pop(tuple(overrides), None)
        if entry is None:
            return None
        if plain is not None and entry.plain == plain:
            return entry
        entry.cancel()
        return None

    def close(self) -> None:
        """Drop what no job took and cancel its simulation (the workers are closed by their owner)."""
        for entry in self.plans.values():
            entry.cancel()
        self.plans.clear()
        self.configs.clear()


def _run_job():
    """What a pickled ``CheckedSweep`` becomes in another process: ``task.run_job``."""
    from heli_cli.launch.task import run_job

    return run_job
