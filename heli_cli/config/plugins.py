"""The plugins' configs: ``hydra/launcher=batched`` (``hydra.launcher.window``), ``hydra/launcher=heli_slurm``
(the base of the ``slurm`` preset: ``hydra.launcher.jobs_per_task``) and ``hydra/sweeper=heli``.

Configs only (hydra and the submitit plugin's dataclasses): ``config.schema.register`` stores them for
composition without importing the launchers (``hydra_plugins/heli_plugins``), which ``heli_cli.launch.plugins``
registers with Hydra.
"""

from dataclasses import dataclass
from typing import Dict, Optional

from hydra.core.config_store import ConfigStore
from hydra_plugins.hydra_submitit_launcher.config import SlurmQueueConf


@dataclass
class BatchedLauncherConf:
    _target_: str = "hydra_plugins.heli_plugins.batched_launcher.BatchedLauncher"
    #: jobs prepared and simulated ahead of the one being written (memory grows with it, not with the sweep).
    #: Up to 2 x window jobs are held at once (~0.5 MB each: their configs, plan, result); 8 keeps a sweep of
    #: more than 16 jobs at the memory of a 20-job one and two cores as busy as a window of 32 keeps them.
    window: int = 8
    #: threads of the batch; null: every core this process may use
    threads: Optional[int] = None


ConfigStore.instance().store(group="hydra/launcher", name="batched", node=BatchedLauncherConf, provider="heli")


@dataclass
class HeliSweeperConf:
    """The fields of Hydra's ``BasicSweeperConf``."""

    _target_: str = "hydra_plugins.heli_plugins.sweeper.HeliSweeper"
    max_batch_size: Optional[int] = None
    params: Optional[Dict[str, str]] = None


ConfigStore.instance().store(group="hydra/sweeper", name="heli", node=HeliSweeperConf, provider="heli")


@dataclass
class HeliSlurmConf(SlurmQueueConf):
    _target_: str = "hydra_plugins.heli_plugins.slurm_launcher.GroupedSlurmLauncher"
    #: consecutive jobs per Slurm array task; null: ceil(jobs / 256) (a 10 000-job sweep is 250 tasks)
    jobs_per_task: Optional[int] = None


ConfigStore.instance().store(group="hydra/launcher", name="heli_slurm", node=HeliSlurmConf, provider="heli")
