"""``heli table PATH ...``: runs and sweeps as one metric table, filtered, grouped, exported."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from heli_cli.sinks.run_folder import TABLE_NAMES


def table(
    paths: Optional[List[Path]] = typer.Argument(None, help="Run folders, sweep folders or folders holding them [default: outputs]."),
    fmt: Optional[str] = typer.Option(None, "--format", "-f", help="csv, parquet, md, latex or json [default: from --out, else md]."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", help="Write to FILE (atomically) instead of stdout: a new path "
                                       "or a regular file (a symlink: the file it points to)."),
    columns: Optional[List[str]] = typer.Option(None, "--columns", "-c", help="default (overrides, status, headline metrics), all, "
                                                "or names, comma-separated, globs allowed (rmse_*) [default: default for md "
                                                "and latex, all for csv, parquet, json]."),
    where: Optional[List[str]] = typer.Option(None, "--where", "-w", help="Row filter KEY=V, KEY!=V, KEY<V, KEY<=V, KEY>V, KEY>=V; repeat for AND."),
    group_by: Optional[List[str]] = typer.Option(None, "--group-by", "-g", help="Pool rows by these keys (e.g. over seeds)."),
    agg: str = typer.Option("mean,std", "--agg", help="Aggregates for --group-by: mean, std, min, max, median, count."),
    sort: Optional[List[str]] = typer.Option(None, "--sort", "-s", help="Sort rows by these columns, comma-separated (ascending; missing last)."),
    desc: bool = typer.Option(False, "--desc", help="With --sort: descending."),
    precision: int = typer.Option(4, "--precision", help="Decimals in md and latex."),
    save: bool = typer.Option(False, "--save", help=f"Also rewrite {' and '.join(TABLE_NAMES)} in every sweep folder found (only sweeps heli made)."),
    use_index: bool = typer.Option(False, "--index", help="With --where: read only the job folders the run index of "
                                   "each PATH says may match (PATH/.heli-index.sqlite, made or synced here): the same "
                                   "table, faster over many runs."),
) -> None:
    """Collect runs and sweeps into one table: one row per job, overrides then metrics per axis (_1 pitch, _2 yaw).

    Markdown and LaTeX show the default columns with units in the headers; CSV, Parquet and JSON every column.
    """
    from heli_cli.cli.common import fail
    from heli_cli.tables import export
    from heli_cli.tables.conditions import QueryError, split_list
    from heli_cli.tables.query import shape

    if out is not None and fmt is None and out.suffix and export.format_for(out, None) is None:
        fail(f"--out: {out}: unknown suffix {out.suffix!r}; allowed: {', '.join(export.SUFFIXES)} "
             f"(or name the format: --format {'|'.join(export.FORMATS)})")
    fmt = export.format_for(out, fmt) or "md"
    if fmt not in export.FORMATS:
        fail(f"--format: unknown format {fmt!r}; allowed: {', '.join(export.FORMATS)}")
    if fmt == "parquet" and out is None:
        fail("--format parquet: needs --out FILE (Parquet is binary)")
    if precision < 0 or precision > 15:
        fail(f"--precision: must be in 0..15, got {precision}")
    from heli_cli.errors import KeyedError
    from heli_cli.sinks.files import output_target

    if out is not None:
        try:
            output_target(out, "--out")
        except KeyedError as exc:
            fail(str(exc))
    from heli_cli.tables.collect import find_jobs, frame, read_job

    roots = list(paths or [Path("outputs")])
    try:
        jobs = find_jobs(roots)
    except FileNotFoundError as exc:
        fail(f"PATH: no such file or folder: {exc}")
    if not jobs:
        fail(f"PATH: no runs or sweeps under {', '.join(map(str, roots))}")
    if save:
        from heli_cli.tables.owned import sweep_problem
        from heli_cli.tables.sweep_table import write_sweep_table

        sweeps = list(dict.fromkeys(j.sweep for j in jobs if j.sweep is not None))
        for sweep_dir in sweeps:  # all checked before any table is written
            problem = sweep_problem(sweep_dir, jobs)
            if problem is not None:
                fail(f"--save: {sweep_dir} is not a sweep heli made ({problem}); no table saved")
        for sweep_dir in sweeps:
            try:
                write_sweep_table(sweep_dir)
            except (KeyedError, OSError) as exc:
                fail(f"--save: {sweep_dir}: {exc}")
    human = fmt in ("md", "latex")  # for people: the default columns, units in the headers; the rest is data
    chosen = split_list(columns) or (["default"] if human else [])
    if desc and not sort:
        fail("--desc: needs --sort KEY")
    if use_index and where:
        from heli_cli.tables.index import narrow

        try:
            jobs = narrow(jobs, roots, list(where))
        except QueryError as exc:
            fail(str(exc))
    full = frame([read_job(j) for j in jobs])
    try:
        result = shape(full, list(where or []), chosen, split_list(group_by), split_list(agg), split_list(sort), desc)
    except QueryError as exc:
        fail(str(exc))
    if out is not None:
        try:
            export.write(result, out, fmt, precision, units=human)
        except KeyedError as exc:  # the target changed since it was checked
            fail(str(exc))
        except OSError as exc:
            fail(f"--out: cannot write {out}: {exc.strerror or exc}")
        typer.echo(f"{len(result)} row(s) -> {out}", err=True)
    else:
        typer.echo(export.render(result, fmt, precision, units=human), nl=False)
