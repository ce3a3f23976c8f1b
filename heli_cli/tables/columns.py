"""Which columns a table shows, and their headers with units.

``--columns default`` (what ``heli table`` prints in Markdown and LaTeX unless
told otherwise): the job number, and the sweep's folder when the rows come from
several sweeps (a table over several sweeps must tell them apart), the run labels (``name``, ``tags``), the
overridden keys, ``status`` and the headline metrics per axis
(``metrics.labels.HEADLINE``: ``rmse_z1_1``, ``rmse_z1_2``, ``max_abs_z1_1``, ...);
after ``--group-by``: the keys, ``n``, ``n_failed`` and the headline metrics'
aggregates. ``--columns all``: every column (what CSV, Parquet and JSON write unless
told otherwise: they are data). Anything else: names and globs (``query.select``).

``header`` puts the unit after a metric's name, as a paper's table wants it:
``rmse_z1_1`` -> ``rmse_z1_1 [rad]``, ``rmse_z1_1_mean`` -> ``rmse_z1_1_mean [rad]``;
dimensionless metrics, counts and every other column keep their bare name.
"""

from __future__ import annotations

import re

import pandas as pd

from heli_cli.config.identity import KEYS as LABEL_KEYS
from heli_cli.metrics.labels import HEADLINE, unit
from heli_cli.tables.collect import override_columns

DEFAULT = "default"
ALL = "all"
#: Suffixes of an aggregate or a Monte Carlo statistic that keep the metric's unit.
_SAME_UNIT = ("mean", "std", "min", "max", "median", "p95", "worst")
_METRIC = re.compile(r"^(?P<base>[A-Za-z][A-Za-z0-9_]*?)(?:_(?P<axis>[12]))?(?:_(?P<stat>[a-z0-9]+))?$")


def headline_metrics(table: pd.DataFrame) -> list[str]:
    """The headline metric columns the table has, per axis, in ``HEADLINE`` order."""
    return [f"{m}_{axis}" for m in HEADLINE for axis in (1, 2) if f"{m}_{axis}" in table.columns]


def default_columns(table: pd.DataFrame) -> list[str]:
    """The default set of an ungrouped table (see the module docstring)."""
    several = "sweep" in table.columns and table["sweep"].nunique() > 1  # one sweep's rows need no path column
    front = [c for c in ("sweep", "job") if c in table.columns and table[c].notna().any() and (c != "sweep" or several)]
    labels = [k for k in LABEL_KEYS if k in table.columns and k != "notes"]
    status = ["status"] if "status" in table.columns else []
    return [*front, *labels, *override_columns(table), *status, *headline_metrics(table)]


def unit_of(column: str) -> str | None:
    """The unit of a metric column (``rmse_z1_1``, ``rmse_z1_1_mean``, ``t_end``); None for any other column."""
    m = _METRIC.match(column)
    if not m:
        return None
    base, axis, stat = m.group("base"), m.group("axis"), m.group("stat")
    candidates = [(base, stat)]
    if stat and axis is None:  # t_end_mean, or a name whose last part is no statistic: settling_time
        candidates.append((f"{base}_{stat}", None))
    for name, suffix in candidates:
        found = unit(name)
        if found is not None and (suffix is None or suffix in _SAME_UNIT):
            return found
    return None


def header(column: str) -> str:
    """``rmse_z1_1 [rad]``; a column without a unit (or dimensionless) as it is."""
    found = unit_of(str(column))
    return f"{column} [{found}]" if found and found != "-" else str(column)


def with_units(table: pd.DataFrame) -> pd.DataFrame:
    """The table with ``header`` column names (a view for Markdown and LaTeX; the data stays as it is)."""
    return table.rename(columns={c: header(c) for c in table.columns})
