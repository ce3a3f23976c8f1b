"""``heli runs``: the runs and sweeps under ``outputs/``, newest first; with ``--where``/``--sort`` their jobs,
from the run index (``heli_cli.tables.index``)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer


def runs(
    root: Path = typer.Argument(Path("outputs"), help="Folder to look in."),
    limit: int = typer.Option(20, "--limit", "-n", help="Show at most this many entries (0: all)."),
    plain: Optional[bool] = typer.Option(None, "--plain/--rich", help="Plain text columns [default: plain unless stdout is a terminal]."),
    where: Optional[List[str]] = typer.Option(None, "--where", "-w", help="Jobs (of every sweep and run) meeting KEY=V, "
                                              "KEY!=V, KEY<V, KEY<=V, KEY>V, KEY>=V; repeat for AND. Uses the run index."),
    sort: Optional[List[str]] = typer.Option(None, "--sort", "-s", help="Jobs sorted by these columns, comma-separated "
                                             "(ascending; missing last). Uses the run index."),
    desc: bool = typer.Option(False, "--desc", help="With --sort: descending."),
    columns: Optional[List[str]] = typer.Option(None, "--columns", "-c", help="Show these columns of each job (index keys: "
                                                "status, name, notes, host, metrics, config keys), comma-separated."),
    group_by: Optional[List[str]] = typer.Option(None, "--group-by", "-g", help="Pool the jobs by these keys "
                                                 "(mean, std of each metric in --columns, or of the headline metrics)."),
    reindex: bool = typer.Option(False, "--reindex", help="Rebuild the run index of ROOT from its folders first."),
) -> None:
    """List runs and sweeps, newest first: time, status (running and stale jobs too), name and tags, overrides,
    headline metrics (pitch/yaw), notes.

    With --where, --sort, --columns, --group-by or --reindex: one row per job across sweeps, from the run index
    ROOT/.heli-index.sqlite (created here; from then on every job finishing under ROOT adds its row).
    """
    import sys

    from heli_cli.cli.common import fail
    from heli_cli.tables.conditions import split_list

    if not root.is_dir():
        fail(f"ROOT: no such folder: {root}")
    if limit < 0:
        fail(f"--limit: must be >= 0, got {limit}")
    if desc and not sort:
        fail("--desc: needs --sort KEY")
    if plain is None:
        plain = not sys.stdout.isatty()
    if where or sort or columns or group_by or reindex:
        _indexed(root, limit, plain, list(where or []), split_list(sort), desc, split_list(columns), split_list(group_by),
                 reindex)
        return
    from heli_cli.tables.listing import headers, list_entries

    entries = list_entries(root)
    if not entries:
        typer.echo(f"no runs or sweeps under {root}", err=True)
        return
    shown = entries[:limit] if limit else entries
    labels = any(e.labelled for e in shown)
    notes = any(e.notes for e in shown)
    _print([e.cells(labels, notes) for e in shown], headers(labels, notes), plain,
           f"runs and sweeps under {root}", f"{len(shown)} of {len(entries)}", _listing_drop())
    if limit and len(entries) > limit:
        typer.echo(f"({len(entries) - limit} older not shown; --limit 0 shows all)", err=True)


def _indexed(root: Path, limit: int, plain: bool, where: list[str], sort: list[str], desc: bool, columns: list[str],
             group_by: list[str], reindex: bool) -> None:
    """The jobs under ``root`` from its run index: filtered, sorted, as listing rows or the ``columns`` asked for."""
    from heli_cli.cli.common import fail
    from heli_cli.tables import index
    from heli_cli.tables.conditions import QueryError

    try:
        db = index.open_synced(root, reindex)
    except index.IndexError_ as exc:
        fail(f"run index: {exc}")
    if reindex and not (where or sort or columns or group_by):
        count = db.execute("SELECT count(*) FROM runs").fetchone()[0]
        file = index.index_file(root)
        typer.echo(f"run index rebuilt: {count} job(s) -> {file if file is not None else '(in memory)'}", err=True)
        return
    try:
        if group_by:
            _grouped(db, root, plain, where, sort, desc, columns, group_by)
            return
        if columns:
            found = index.query(db, where, sort, desc, ["path", *[c for c in columns if c != "path"]], limit)
            rows = [[_cell(v, key) for key, v in zip(found.columns[1:], row[1:])] + [_display(row[0])]
                    for row in found.rows]
            headers = [*found.columns[1:], "path"]
            drop = headers[-2::-1]  # the columns asked for, the last first; the path stays
        else:
            rows, headers, found = _listing_rows(db, root, where, sort, desc, limit)
            drop = _listing_drop()
    except QueryError as exc:
        fail(str(exc))
    if not found.total:
        typer.echo(f"no job under {root} meets {' and '.join(where) or 'the query'}", err=True)
        return
    _print(rows, headers, plain, f"jobs under {root}", f"{len(rows)} of {found.total}", drop)
    if limit and found.total > limit:
        typer.echo(f"({found.total - limit} more not shown; --limit 0 shows all)", err=True)


def _listing_rows(db, root: Path, where, sort, desc, limit):
    """Index rows as the listing's entries (a job of a sweep is its own entry)."""
    import json

    from heli_cli.tables import index
    from heli_cli.tables.listing import HEADLINE, Entry, folder_time, headers

    metrics = index.present(db, [f"{key}_{i}" for key, _, _ in HEADLINE for i in (1, 2)])
    wanted = ["path", "status", "name", "tags", "notes", "overrides", "sweep", *metrics]
    found = index.query(db, where, sort, desc, wanted, limit)  # the index holds ROOT's jobs only
    entries = []
    for row in found.rows:
        cell = dict(zip(wanted, row))
        path = Path(cell["path"])
        entries.append(Entry("job" if cell["sweep"] else "run", Path(_display(cell["path"])), folder_time(path),
                             cell["status"],
                             json.loads(cell["overrides"] or "[]"), {k: cell[k] for k in metrics}, cell["name"],
                             tuple(t for t in (cell["tags"] or "").split(",") if t), cell["notes"]))
    labels = any(e.labelled for e in entries)
    notes = any(e.notes for e in entries)
    return [e.cells(labels, notes) for e in entries], headers(labels, notes), found


def _grouped(db, root: Path, plain: bool, where, sort, desc, columns, group_by) -> None:
    """``--group-by``: the jobs pooled by ``tables.query.group`` (mean and std over the jobs with a result)."""
    import pandas as pd

    from heli_cli.tables import index
    from heli_cli.tables.listing import HEADLINE
    from heli_cli.tables.query import group, order

    metrics = columns or index.present(db, [f"{key}_{i}" for key, _, _ in HEADLINE for i in (1, 2)])
    wanted = list(dict.fromkeys([*group_by, "status", *metrics]))
    found = index.query(db, where, (), False, wanted, 0)
    table = pd.DataFrame(found.rows, columns=wanted)
    for key in metrics:
        table[key] = pd.to_numeric(table[key], errors="coerce")
    result = order(group(table, group_by, ["mean", "std"], [m for m in metrics if m not in group_by]), sort, desc)
    rows = [[_cell(v) for v in row] for row in result.itertuples(index=False)]
    headers = [str(c) for c in result.columns]
    _print(rows, headers, plain, f"jobs under {root} by {', '.join(group_by)}",
           f"{len(rows)} group(s) of {found.total} job(s)", headers[:len(group_by) - 1:-1])  # the groups' keys stay


def _listing_drop() -> tuple[str, ...]:
    """The listing's columns a narrow terminal leaves out, in that order: notes, name, kind, overrides, then the
    headline metrics but the first (rmse), the last first."""
    from heli_cli.tables.listing import HEADLINE

    return ("notes", "name", "kind", "overrides", *[header for _, header, _ in HEADLINE[:0:-1]])


#: Columns of the index holding a time (seconds since the epoch): shown as the local date and time.
TIMES = ("started", "heartbeat", "finished")


def _cell(value, key: str = "") -> str:
    import math

    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if key in TIMES and isinstance(value, (int, float)):
        from datetime import datetime

        return datetime.fromtimestamp(value).strftime("%Y-%m-%d %H:%M:%S")
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _display(path: str) -> str:
    import os

    here = os.path.realpath(os.getcwd())
    return os.path.relpath(path, here) if path.startswith(here + os.sep) else path


def _print(rows: list[list[str]], header_row, plain: bool, title: str, caption: str, drop=()) -> None:
    """The table: plain columns off a terminal; on one, rich, as wide as the terminal at most, where a number is
    never split (its column keeps its width, its header wraps) and text columns are cut with an ellipsis instead;
    when even that is too wide, the columns of ``drop`` are left out, in that order, and the caption says which."""
    if plain:
        from tabulate import tabulate

        typer.echo(tabulate(rows, headers=list(header_row), tablefmt="plain", disable_numparse=True))
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table
    from rich.text import Text

    console = Console()
    shown = fit_columns(rows, list(header_row), console.width, drop)
    widths, width = column_widths([[row[i] for i in shown] for row in rows], [header_row[i] for i in shown],
                                  console.width)
    if width > console.width:  # what must stay is wider than the terminal: lines wrap, numbers stay whole
        console = Console(width=width)
    hidden = [header_row[i] for i in range(len(header_row)) if i not in shown]
    if hidden:
        named = ", ".join(hidden) if len(hidden) <= 6 else f"{', '.join(hidden[:5])} and {len(hidden) - 5} more"
        caption += f"; not shown at {console.width} columns: {named} (--plain shows every column)"
    table = Table(title=escape(title), caption=escape(caption))
    for i, w in zip(shown, widths):
        numeric = _numeric([row[i] for row in rows])
        table.add_column(Text(header_row[i], no_wrap=False, overflow="ellipsis"), justify="right" if numeric else "left",
                         no_wrap=True, overflow="ellipsis", width=w)
    for row in rows:
        table.add_row(*(Text(row[i]) for i in shown))
    console.print(table)


#: The narrowest a text column is cut to (with its ellipsis).
MIN_TEXT = 8
#: Columns never cut: numbers, and these.
WHOLE = ("time", "kind", *TIMES)


def _whole(cells: list[str], header: str) -> bool:
    return header in WHOLE or _numeric(cells)


def column_widths(rows: list[list[str]], header_row: list[str], total: int) -> tuple[list[int], int]:
    """(each column's width, the table's width) for a rich table of ``total`` columns: a number column (and
    ``WHOLE``) as wide as its widest cell (its header wraps between words); text columns share what is left,
    the narrow ones whole first, each at least ``MIN_TEXT``."""
    columns = [[row[i] for row in rows] for i in range(len(header_row))]
    natural = []
    for cells, header in zip(columns, header_row):
        head = max(map(len, header.split())) if _whole(cells, header) and header.strip() else len(header)
        natural.append(max([head, *map(len, cells)]))
    fixed = [i for i, h in enumerate(header_row) if _whole(columns[i], h)]
    text = sorted((i for i in range(len(header_row)) if i not in fixed), key=lambda i: natural[i])
    widths = list(natural)
    left = total - (3 * len(header_row) + 1) - sum(natural[i] for i in fixed)
    for k, i in enumerate(text):
        share = max(MIN_TEXT, left // (len(text) - k)) if len(text) > k else 0
        widths[i] = min(natural[i], max(share, min(natural[i], MIN_TEXT)))
        left -= widths[i]
    return widths, sum(widths) + 3 * len(header_row) + 1


def fit_columns(rows: list[list[str]], header_row: list[str], total: int, drop=()) -> list[int]:
    """The indices of the columns shown in ``total`` terminal columns: all, or all but the first of ``drop``
    (header names, in the order they go) that must go for the table to fit."""
    shown = list(range(len(header_row)))
    for name in drop:
        if column_widths([[row[i] for i in shown] for row in rows], [header_row[i] for i in shown], total)[1] <= total:
            break
        shown = [i for i in shown if header_row[i] != name]
    return shown


def _numeric(cells: list[str]) -> bool:
    """A column of numbers (``0.14``, ``0.14/0.15``, ``-``, or empty): one that must never be split."""
    import re

    number = re.compile(r"^(-|[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|nan|inf)$")
    parts = [p for c in cells if c for p in c.split("/")]
    return bool(parts) and all(number.match(p) for p in parts)
