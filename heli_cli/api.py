"""heli from Python (a notebook, a script): compose, simulate, load runs, tabulate them.

    import heli_cli as heli

    cfg = heli.compose_config("case=2", "sim.T=5")        # the CLI's own spelling
    traj, metrics = heli.simulate("case=2", "sim.T=5")     # in memory, no folder
    run = heli.load_run("outputs/runs/2026-12-16/10-00-00-000000")
    run.config.controller.c1, run.metrics["rmse_z1_1"], run.timeseries["z1_1"]
    table = heli.runs("outputs")                           # the table of ``heli table``

Every function here is also what the command line uses underneath; nothing is
written except by ``heli run`` itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


def compose_config(*overrides: str, config_name: str = "config"):
    """heli's config (an OmegaConf DictConfig) with Hydra overrides, spelled as on the command line.

    ``compose_config("case=2", "sim.T=5")``: the case needs no quotes (``case="2"`` works too).
    Raises ``KeyedError`` naming the key for an unknown key or option.
    """
    from heli_cli.errors import ConfigError
    from heli_cli.config.compose import compose_config as compose, one_line
    from heli_cli.overrides import quote_case

    try:
        return compose(*quote_case(list(overrides)), config_name=config_name)
    except Exception as exc:  # Hydra's composition errors, as the CLI reports them
        raise ConfigError("override", one_line(exc)) from exc


def simulate(*overrides: str, progress=None):
    """Build and simulate one run in memory; returns ``(Trajectory, metrics dict)``.

    ``traj.to_pandas()`` gives the time series as ``timeseries.parquet`` holds it.
    Monte Carlo (``mc.n > 0``) runs with ``heli run``; here it is refused.
    """
    from heli_cli.config.plan import build_plan
    from heli_cli.errors import KeyedError

    plan = build_plan(compose_config(*overrides))
    if plan.study is not None:
        raise KeyedError("mc.n", "simulate() runs one experiment; run a Monte Carlo study with heli run")
    return plan.experiment.run(progress)


@dataclass
class Run:
    """One run folder read back: its config, its ``metrics.json`` and (on first use) its time series."""

    path: Path
    config: object  #: the job's resolved config (``.hydra/config.yaml``) as a DictConfig, None if absent
    payload: dict  #: ``metrics.json`` as written (status, metrics, provenance, ...)
    _timeseries: object = field(default=None, repr=False)

    @property
    def status(self) -> str:
        return self.payload.get("status", "missing")

    @property
    def metrics(self) -> dict:
        return self.payload.get("metrics") or {}

    @property
    def tags(self) -> list[str]:
        """The run's tags (``tags=[paper,fig2]``), a list; [] for none."""
        tags = self.payload.get("tags")
        return [str(t) for t in tags] if isinstance(tags, list) else []

    @property
    def timeseries(self):
        """``timeseries.parquet`` as a pandas DataFrame (columns ``t``, ``x1_1``, ...); None if the run has none."""
        from heli_cli.sinks.run_folder import has_timeseries, read_timeseries

        if self._timeseries is None and has_timeseries(self.path):
            self._timeseries = read_timeseries(self.path)
        return self._timeseries

    def trajectory(self):
        """The time series as a ``Trajectory`` (signals as (n, 2) arrays), or None."""
        from heli_cli.sim.trajectory import Trajectory

        frame = self.timeseries
        return None if frame is None else Trajectory.from_pandas(frame, self.status, self.metrics.get("t_end"))


def load_run(path) -> Run:
    """A run folder (or one job folder of a sweep) read back; raises ``KeyedError`` if it is not one."""
    from heli_cli.errors import KeyedError
    from heli_cli.sinks.run_folder import CONFIG_SNAPSHOT, METRICS, load_config_snapshot, read_metrics

    folder = Path(path).expanduser()
    has_snapshot = (folder / CONFIG_SNAPSHOT).is_file()
    if not (folder / METRICS).is_file() and not has_snapshot:
        raise KeyedError("path", f"{folder} is not a heli run folder (no {METRICS}, no {CONFIG_SNAPSHOT})")
    config = load_config_snapshot(folder) if has_snapshot else None
    return Run(folder, config, read_metrics(folder))


def runs(*paths, fill: bool = True):
    """The table of ``heli table PATHS`` as a pandas DataFrame: one row per job of the runs and sweeps under ``paths``.

    With no path, ``outputs/`` of the working directory. Columns: sweep, job, the
    overridden keys, status, error, message, the metrics, provenance, path; ``tags`` holds a list per row.
    """
    from heli_cli.tables.collect import collect

    table = collect([Path(p) for p in (paths or ("outputs",))], fill=fill)
    if "tags" in table.columns:  # one comma-joined cell in heli table's text; a list of the run's tags here
        table["tags"] = table["tags"].map(_tag_list).astype(object)
    return table


def _tag_list(cell) -> list[str]:
    """A table's ``tags`` cell (``paper,fig2``, missing for none) as a list."""
    return [t for t in cell.split(",") if t] if isinstance(cell, str) else []
