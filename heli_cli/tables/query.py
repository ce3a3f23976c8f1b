"""Filter, select and aggregate a metric table, from plain strings (never eval'd).

``where``: ``key=value``, ``key!=value``, ``key<value``, ``key<=value``,
``key>value``, ``key>=value``; several conditions all have to hold. A numeric
column compares numbers, a text column compares text (only ``=`` and ``!=``);
on ``tags`` (a comma-joined list), ``tags=paper`` holds when ``paper`` is one of
the tags and ``tags!=paper`` when it is not.
``columns``: names or shell-style patterns (``rmse_*``). ``group_by``: keys whose
rows are pooled (e.g. over seeds) with ``mean``, ``std`` (sample, ddof 1),
``min``, ``max``, ``median``, ``count``; the result has the keys, ``n`` (rows in
the group with a result, i.e. a status not in ``collect.FAILED``), ``n_failed``
(rows whose job failed: ``error``, ``missing``, ``corrupt``, ``interrupted``) and
``<metric>_<agg>`` columns over the rows with a result only.
"""

from __future__ import annotations

import fnmatch
import math

import pandas as pd

from heli_cli.config.identity import KEYS as LABEL_KEYS
from heli_cli.tables.collect import FAILED, LIST_COLUMNS, metric_columns
from heli_cli.tables.conditions import Condition, QueryError, parse_condition

AGGREGATES = ("mean", "std", "min", "max", "median", "count")


def _number(text: str, cond: Condition) -> float:
    try:
        value = float(text)
    except ValueError:
        raise QueryError("--where", f"{cond}: {cond.column} is numeric, {text!r} is not a number") from None
    return value


def _mask(table: pd.DataFrame, cond: Condition) -> pd.Series:
    if cond.column in LABEL_KEYS and cond.column not in table.columns:  # no run is labelled: every label is empty
        table = table.assign(**{cond.column: pd.Series([None] * len(table), index=table.index, dtype=object)})
    if cond.column not in table.columns:
        raise QueryError("--where", f"unknown column {cond.column!r}; columns: {', '.join(map(str, table.columns))}")
    col = table[cond.column]
    if cond.column in LIST_COLUMNS:
        if cond.op not in ("=", "!="):
            raise QueryError("--where", f"{cond}: {cond.column} is a list; only = (one of them) and != (none of them) apply")
        has = col.astype(object).map(lambda v: isinstance(v, str) and cond.value in v.split(",")).astype(bool)
        return has if cond.op == "=" else ~has
    numeric = pd.api.types.is_numeric_dtype(col) and not pd.api.types.is_bool_dtype(col)
    if numeric:
        value = _number(cond.value, cond)
        data = col.astype("float64")
        if math.isnan(value):
            hit = data.isna()
            return ~hit if cond.op == "!=" else hit
    else:
        if cond.op not in ("=", "!="):
            raise QueryError("--where", f"{cond}: {cond.column} is text; only = and != apply")
        data = col.astype(object).map(lambda v: None if v is None or (isinstance(v, float) and math.isnan(v)) else _plain(v))
        value = cond.value
    ops = {"=": data.eq, "!=": data.ne, "<": data.lt, "<=": data.le, ">": data.gt, ">=": data.ge}
    return ops[cond.op](value).fillna(cond.op == "!=").astype(bool)


def _plain(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def where(table: pd.DataFrame, conditions) -> pd.DataFrame:
    """Rows meeting every condition (strings or ``Condition``)."""
    mask = pd.Series(True, index=table.index)
    for cond in conditions:
        cond = cond if isinstance(cond, Condition) else parse_condition(cond)
        mask &= _mask(table, cond)
    return table[mask].reset_index(drop=True)


def select(table: pd.DataFrame, patterns, option: str = "--columns") -> list[str]:
    """Column names matching ``patterns`` (names or globs), in pattern order, each once."""
    out: list[str] = []
    for pattern in patterns:
        hits = [c for c in table.columns if fnmatch.fnmatchcase(str(c), pattern)]
        if not hits:
            raise QueryError(option, f"no column matches {pattern!r}; columns: {', '.join(map(str, table.columns))}")
        out.extend(h for h in hits if h not in out)
    return out


def group(table: pd.DataFrame, keys, aggregates, metrics=None) -> pd.DataFrame:
    """Pool the rows of each ``keys`` group; ``metrics`` default to every numeric metric column."""
    keys = select(table, keys, "--group-by")
    for agg in aggregates:
        if agg not in AGGREGATES:
            raise QueryError("--agg", f"unknown aggregate {agg!r}; allowed: {', '.join(AGGREGATES)}")
    if not aggregates:
        raise QueryError("--agg", f"needs at least one of {', '.join(AGGREGATES)}")
    candidates = metric_columns(table) if metrics is None else [m for m in metrics if m not in keys]
    values = [c for c in candidates if c not in keys and pd.api.types.is_numeric_dtype(table[c]) and not pd.api.types.is_bool_dtype(table[c])]
    failed = table["status"].isin(FAILED) if "status" in table.columns else pd.Series(False, index=table.index)
    numeric = table[values].astype("float64")
    numeric.loc[failed] = math.nan  # a failed job's partial numbers are no result
    counts = pd.DataFrame({"__ok": (~failed).astype("int64"), "__failed": failed.astype("int64")}, index=table.index)
    grouped = pd.concat([table[keys], counts, numeric], axis=1).groupby(keys, dropna=False, sort=True)
    out = grouped[["__ok", "__failed"]].sum().rename(columns={"__ok": "n", "__failed": "n_failed"})
    if values:
        stats = grouped[values].agg(list(aggregates))
        stats.columns = [f"{metric}_{agg}" for metric, agg in stats.columns]
        out = out.join(stats)
    return out.reset_index()


def order(table: pd.DataFrame, keys, descending: bool = False) -> pd.DataFrame:
    """Rows sorted by ``keys`` (ascending, or all descending), stable, missing values last."""
    keys = list(keys)
    for key in keys:
        if key not in table.columns:
            raise QueryError("--sort", f"unknown column {key!r}; columns: {', '.join(map(str, table.columns))}")
    if not keys:
        return table
    return table.sort_values(keys, ascending=not descending, na_position="last", kind="mergesort").reset_index(drop=True)


def shape(table: pd.DataFrame, conditions=(), columns=(), group_by=(), aggregates=("mean", "std"),
          sort=(), descending: bool = False) -> pd.DataFrame:
    """where -> (group-by) -> sort -> columns: the one pipeline behind ``heli table`` and studies.

    ``columns``: names and globs, or ``["default"]`` / ``["all"]`` (``tables.columns``);
    empty is all. ``sort`` may name a column that ``columns`` leaves out.
    """
    from heli_cli.tables.columns import ALL, DEFAULT, default_columns, headline_metrics

    rows = where(table, conditions)
    columns = [] if list(columns) == [ALL] else list(columns)
    if group_by:
        if columns == [DEFAULT]:
            chosen = headline_metrics(rows)
        else:
            chosen = select(rows, columns) if columns else None
        return order(group(rows, group_by, list(aggregates), chosen), sort, descending)
    rows = order(rows, sort, descending)
    if columns == [DEFAULT]:
        return rows[default_columns(rows)]
    return rows[select(rows, columns)] if columns else rows
