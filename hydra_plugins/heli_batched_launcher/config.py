"""The launcher's config: ``hydra/launcher=batched`` and its fields (``hydra.launcher.window=64``)."""

from dataclasses import dataclass
from typing import Optional

from hydra.core.config_store import ConfigStore


@dataclass
class BatchedLauncherConf:
    _target_: str = "hydra_plugins.heli_batched_launcher.batched_launcher.BatchedLauncher"
    #: jobs prepared and simulated ahead of the one being written (memory grows with it, not with the sweep)
    window: int = 32
    #: threads of the batch; null: every core this process may use
    threads: Optional[int] = None


ConfigStore.instance().store(group="hydra/launcher", name="batched", node=BatchedLauncherConf, provider="heli")
