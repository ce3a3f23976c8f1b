"""Hydra's basic sweeper, with the check of every job's config at the cost of one composition per set of group choices.

``BasicSweeper.validate_batch_is_legal`` composes every job's sweep config with
Hydra's loader (a composition a job, a large share of a sweep job's cost besides its simulation)
before the launcher composes it again. This sweeper checks the same jobs with
``heli_cli.config.sweep_compose.SweepComposer`` (Hydra's result, composed once per set
of group choices), and not at all the jobs that ``heli run`` checked already in this
process (the same arguments, the same composition); on Hydra's joblib launcher, its loky
workers end with this process (``heli_cli.sinks.parent_death``); everything else is the basic sweeper's.
"""

from typing import Sequence

import heli_cli.config.plugins  # noqa: F401  (stores hydra/sweeper=heli)
from heli_cli.config.hydra_private import basic_sweeper

# hydra._internal.core_plugins.basic_sweeper.BasicSweeper, through heli's one module of Hydra's private API
BasicSweeper = basic_sweeper()


class HeliSweeper(BasicSweeper):
    def setup(self, *, hydra_context, task_function, config) -> None:
        """Hydra's setup; on Hydra's joblib launcher, every loky worker begins by asking to end with this process
        (``heli_cli.sinks.parent_death``): an idle one too, not only one that runs a job."""
        super().setup(hydra_context=hydra_context, task_function=task_function, config=config)
        parallel = getattr(self.launcher, "joblib", None)  # hydra-joblib-launcher: its joblib.Parallel's keywords
        if isinstance(parallel, dict):
            from heli_cli.sinks.parent_death import die_with_pool_parent

            parallel.setdefault("initializer", die_with_pool_parent)  # a keyword Parallel hands its loky pool

    def validate_batch_is_legal(self, batch: Sequence[Sequence[str]]) -> None:
        """Compose each job that ``heli run``'s own check (``launch.ahead.Ahead``, on the task) has not passed."""
        from heli_cli.config.sweep_compose import SweepComposer

        assert self.config is not None and self.hydra_context is not None
        ahead = getattr(getattr(self.launcher, "task_function", None), "ahead", None)
        composer = SweepComposer(self.hydra_context.config_loader, self.config)
        for overrides in batch:
            if ahead is None or not ahead.was_checked(overrides):
                composer.validate(list(overrides))
        if hasattr(self.launcher, "composer"):  # the batched launcher: its configs composed once, not twice
            self.launcher.composer = composer
