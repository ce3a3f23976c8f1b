"""heli's two Hydra callbacks, registered in ``conf/config.yaml`` under ``hydra.callbacks``.

``config.guard`` allows these two and no others (``CALLBACKS``).
"""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

#: True while a caller that writes the sweep table itself runs the multirun (``caller_writes_table``).
_CALLER_WRITES_TABLE: ContextVar[bool] = ContextVar("heli_caller_writes_table", default=False)


@contextmanager
def caller_writes_table():
    """Within this block ``SweepTable`` leaves the table to the caller (``heli run -m`` writes it after the
    multirun returns, whatever happened): a long sweep's table is then built once, not twice."""
    token = _CALLER_WRITES_TABLE.set(True)
    try:
        yield
    finally:
        _CALLER_WRITES_TABLE.reset(token)


class SweepTable(Callback):
    """Write the sweep table when a multirun ends.

    Hydra skips ``on_multirun_end`` when a job raised, so ``heli run -m`` writes
    the table itself after the multirun returns (and this callback then does
    nothing: ``caller_writes_table``); it covers sweeps started some other way
    (``heli_cli.launch.task.hydra_task`` called from Python). Imports pandas only
    when it fires.
    """

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        if _CALLER_WRITES_TABLE.get():
            return
        from heli_cli.tables.sweep_table import write_sweep_table

        write_sweep_table(str(config.hydra.sweep.dir))


class ReleaseJobConfigs(Callback):
    """Drop the two configs Hydra keeps in every finished job's ``JobReturn``.

    The basic launcher returns all of a sweep's JobReturns at its end, each with a
    deep copy of the job's config and of its Hydra config (~0.2 MB a job), so in one
    process a sweep's memory would grow with its length. Nothing reads them after
    ``on_job_end`` (the sweeper reads ``return_value``). Registered after
    ``SweepTable``.
    """

    def on_job_end(self, config, job_return, **kwargs) -> None:
        job_return.cfg = None
        job_return.hydra_cfg = None
