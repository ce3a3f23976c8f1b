"""heli's grid sweeper (``hydra/sweeper=heli``): the jobs of Hydra's basic sweeper, each checked at the cost of one
composition per set of group choices.

Built on Hydra's public ``Sweeper``: the jobs are ``hydra.sweeper.params`` then the command line's overrides,
split as the basic sweeper splits them (``heli_cli.overrides.split_jobs``: the same jobs, in the same order,
numbered from 0), launched in batches of ``max_batch_size`` (null: one batch), after ``multirun.yaml`` is written
in the sweep folder (Hydra's text, written atomically). Where the basic sweeper composes every job's config with
Hydra's loader before the launcher composes it again, this sweeper checks the same jobs with
``heli_cli.config.sweep_compose.SweepComposer`` (Hydra's result, composed once per set of group choices), and not
at all the jobs that ``heli run`` checked already in this process (the same arguments, the same composition). On
Hydra's joblib launcher, its loky workers end with this process (``heli_cli.sinks.parent_death``).
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Sequence

from hydra.plugins.sweeper import Sweeper

import heli_cli.config.plugins  # noqa: F401  (stores hydra/sweeper=heli)


def batches(jobs: list, max_batch_size: Optional[int]) -> list[list]:
    """``jobs`` in consecutive batches of ``max_batch_size`` (None: all in one batch, also when there are none)."""
    if max_batch_size is None:
        return [jobs]
    if not isinstance(max_batch_size, int) or max_batch_size <= 0:
        from heli_cli.errors import KeyedError

        raise KeyedError("hydra.sweeper.max_batch_size", f"must be a positive integer or null, got {max_batch_size!r}")
    return [jobs[i:i + max_batch_size] for i in range(0, len(jobs), max_batch_size)]


class HeliSweeper(Sweeper):
    def __init__(self, max_batch_size: Optional[int] = None, params: Optional[Dict[str, str]] = None) -> None:
        super().__init__()
        self.max_batch_size = max_batch_size
        self.params = params or {}
        self.hydra_context = None
        self.config = None
        self.launcher = None

    def setup(self, *, hydra_context, task_function, config) -> None:
        """The launcher of ``config``; on Hydra's joblib launcher, every loky worker begins by asking to end with
        this process (``heli_cli.sinks.parent_death``): an idle one too, not only one that runs a job."""
        from hydra.core.plugins import Plugins

        self.hydra_context, self.config = hydra_context, config
        self.launcher = Plugins.instance().instantiate_launcher(hydra_context=hydra_context,
                                                                task_function=task_function, config=config)
        parallel = getattr(self.launcher, "joblib", None)  # hydra-joblib-launcher: its joblib.Parallel's keywords
        if isinstance(parallel, dict):
            from heli_cli.sinks.parent_death import die_with_pool_parent

            parallel.setdefault("initializer", die_with_pool_parent)  # a keyword Parallel hands its loky pool

    def sweep(self, arguments: List[str]) -> Any:
        """Write ``multirun.yaml``, then launch the jobs batch by batch; the launcher's job returns, one list a batch.

        A failed job's return value raises here, as it does in Hydra's basic sweeper, once its batch has ended.
        """
        from pathlib import Path

        from omegaconf import OmegaConf

        from heli_cli.overrides import split_jobs
        from heli_cli.sinks.files import atomic_path
        from heli_cli.sinks.run_folder import SWEEP_MARKER

        assert self.config is not None and self.launcher is not None and self.hydra_context is not None
        params = [f"{key}={value}" for key, value in self.params.items()]
        jobs = split_jobs([*params, *arguments], config_loader=self.hydra_context.config_loader)
        planned = batches(jobs, self.max_batch_size)
        sweep_dir = Path(self.config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(sweep_dir / SWEEP_MARKER, key="hydra.sweep.dir") as tmp:
            tmp.write_text(OmegaConf.to_yaml(self.config), encoding="utf-8")
        returns = []
        first = 0
        for batch in planned:
            self.validate_batch_is_legal(batch)
            results = self.launcher.launch(batch, initial_job_idx=first)
            for result in results:
                _ = result.return_value  # raises a failed job's error
            first += len(batch)
            returns.append(results)
        return returns

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        """Compose each job that ``heli run``'s own check (``launch.checked_sweep``: the task) has not passed."""
        from heli_cli.config.sweep_compose import SweepComposer

        assert self.config is not None and self.hydra_context is not None
        ahead = getattr(getattr(self.launcher, "task_function", None), "ahead", None)
        composer = SweepComposer(self.hydra_context.config_loader, self.config, kept=ahead)
        for overrides in batch:
            if ahead is None or not ahead.was_checked(overrides):
                composer.validate(list(overrides))
        if hasattr(self.launcher, "composer"):  # the batched launcher: its configs composed once, not twice
            self.launcher.composer = composer
