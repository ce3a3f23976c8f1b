"""A Hydra callback that writes the sweep table when a multirun ends.

Hydra skips ``on_multirun_end`` when a job raised, so ``heli run -m`` also writes
the table itself after the multirun returns; this callback covers sweeps started
some other way (``heli_cli.cli.hydra_app.hydra_task`` called from Python). Registered in
``conf/config.yaml`` under ``hydra.callbacks``; imports pandas only when it fires.
"""

from __future__ import annotations

from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig


class SweepTable(Callback):
    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from heli_cli.sweeps.sweep_table import write_sweep_table

        write_sweep_table(str(config.hydra.sweep.dir))
