"""The plugins' configs: ``hydra/launcher=batched`` (fields: ``hydra.launcher.window=64``) and ``hydra/sweeper=heli``."""

from dataclasses import dataclass
from typing import Dict, Optional

from hydra.core.config_store import ConfigStore


@dataclass
class BatchedLauncherConf:
    _target_: str = "hydra_plugins.heli_plugins.batched_launcher.BatchedLauncher"
    #: jobs prepared and simulated ahead of the one being written (memory grows with it, not with the sweep)
    window: int = 32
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
