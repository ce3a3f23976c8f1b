"""The Hydra launcher plugin: jobs run in this process, in order, their simulations batched on every core.

The work is ``heli_cli.launch.batched.run_jobs``; this class is the Hydra side
(what Hydra's basic launcher does around its job loop: globals, logging, the
sweep folder).
"""

import logging
from pathlib import Path
from typing import Optional, Sequence

from hydra.core.utils import JobReturn, configure_log, setup_globals
from hydra.plugins.launcher import Launcher
from hydra.types import HydraContext, TaskFunction
from omegaconf import DictConfig

import heli_cli.config.plugins  # noqa: F401  (stores hydra/launcher=batched)

log = logging.getLogger(__name__)


class BatchedLauncher(Launcher):
    def __init__(self, window: int = 8, threads: Optional[int] = None) -> None:
        super().__init__()
        self.window, self.threads = window, threads
        self.composer = None  #: the sweeper's SweepComposer (hydra/sweeper=heli), reused
        self.config: Optional[DictConfig] = None
        self.task_function: Optional[TaskFunction] = None
        self.hydra_context: Optional[HydraContext] = None

    def setup(self, *, hydra_context: HydraContext, task_function: TaskFunction, config: DictConfig) -> None:
        self.config, self.hydra_context, self.task_function = config, hydra_context, task_function

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        from heli_cli.launch.batched import run_jobs
        setup_globals()
        assert self.config is not None and self.hydra_context is not None and self.task_function is not None
        configure_log(self.config.hydra.hydra_logging, self.config.hydra.verbose)
        Path(str(self.config.hydra.sweep.dir)).mkdir(parents=True, exist_ok=True)
        log.info(f"Launching {len(job_overrides)} jobs locally, batched")
        from heli_cli.config.sweep_compose import SweepComposer
        from heli_cli.sinks.run_folder import COMPARISON

        checked = getattr(self.task_function, "ahead", None)  # launch.checked_sweep.CheckedSweep
        composer = self.composer if self.composer is not None else SweepComposer(
            self.hydra_context.config_loader, self.config, kept=checked)
        return run_jobs(self.hydra_context, self.task_function, self.config, job_overrides, initial_job_idx,
                        window=self.window, threads=self.threads, composer=composer, checked=checked,
                        comparison=Path(str(self.config.hydra.sweep.dir)) / COMPARISON)
