"""``heli diff A B``: two runs (or a run and each job of a sweep) side by side: config, then metrics."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer


def diff(
    a: Path = typer.Argument(..., help="A run folder (or a sweep folder)."),
    b: Path = typer.Argument(..., help="A run folder, or a sweep folder: A against each of its jobs."),
    metrics: Optional[List[str]] = typer.Option(None, "--metrics", "-m", help="Metrics to show, comma-separated; globs allowed (rmse_*) [default: all]."),
    precision: int = typer.Option(4, "--precision", help="Decimals of the numbers."),
) -> None:
    """The config keys that differ (resolved), then every metric: A, B, B-A and (B-A)/|A|, with units."""
    from heli_cli.cli.common import fail
    from heli_cli.errors import KeyedError
    from heli_cli.tables.diff import NUMBER_COLUMNS, shown_deltas
    from heli_cli.tables.diff import diff as run_diff
    from heli_cli.tables.export import to_markdown
    from heli_cli.tables.conditions import split_list

    if precision < 0 or precision > 15:
        fail(f"--precision: must be in 0..15, got {precision}")
    patterns = split_list(metrics)
    try:
        pairs = run_diff(a, b, patterns)
    except KeyedError as exc:
        fail(str(exc))
    if patterns and all(d.metrics.empty for d in pairs):
        fail(f"--metrics: no metric matches {', '.join(patterns)}")
    blocks = []
    for d in pairs:
        lines = [f"A: {d.a}  ({d.status[0]})", f"B: {d.b}  ({d.status[1]})", *(f"  {p}" for p in d.problems), ""]
        if d.config is None:
            lines.append("config: not compared (a snapshot cannot be read)")
        elif d.config.empty:
            lines.append("config: the same")
        else:
            lines += [f"config: {len(d.config)} key(s) differ", "", to_markdown(d.config, precision).rstrip("\n")]
        shown = to_markdown(shown_deltas(d.metrics, precision), right=NUMBER_COLUMNS).rstrip("\n")
        lines += ["", "metrics:", "", shown if not d.metrics.empty else "(none)"]
        blocks.append("\n".join(lines))
    typer.echo("\n\n".join(blocks))
