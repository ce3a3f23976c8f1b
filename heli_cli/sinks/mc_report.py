"""Monte Carlo outputs: the per-scenario Parquet table, the summary JSON, the terminal table and progress."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from heli_cli.metrics.labels import HEADLINE, LABELS, RUN_LABELS
from heli_cli.sinks.files import write_json, write_parquet
from heli_cli.sinks.run_folder import MC_METRICS, MC_SUMMARY
from heli_cli.sinks.terminal import print_next, progress_bar, value_text


def write_study(run_dir: Path, rows, summary: dict) -> None:
    """``mc_metrics.parquet`` (one row per scenario; None: already streamed there) and ``mc_summary.json``."""
    if rows is not None:
        write_parquet(Path(run_dir) / MC_METRICS, rows)
    write_json(Path(run_dir) / MC_SUMMARY, summary)


def print_study(summary: dict, title: str, run_dir: str, console: Console | None = None,
                wall_time_s: float | None = None) -> None:
    """Median / 95th percentile / worst per axis, and P(leave the envelope) with its 95 % interval;
    then the statuses, what was varied, the wall time, the run folder and the commands that come next."""
    console = console or Console()
    le = summary["left_envelope"]
    caption = (f"P(leave envelope) = {le['probability']:.4g} ({le['count']} of {summary['n']}), "
               f"95 % CI [{le['ci95_low']:.4g}, {le['ci95_high']:.4g}] · worst: scenario "
               f"{summary['worst']['scenario']} by {summary['worst']['by']}")
    table = Table(title=escape(title), caption=escape(caption))
    table.add_column("metric")
    for axis in ("pitch", "yaw"):
        for stat in ("median", "p95", "worst"):
            table.add_column(f"{axis} {stat}", justify="right")
    for key in HEADLINE:
        cells = [value_text(LABELS[key].fmt, summary[f"{key}_{a}"][s]) for a in (1, 2) for s in ("median", "p95", "worst")]
        table.add_row(escape(LABELS[key].header), *cells)
    console.print(table)
    counts = ", ".join(f"{k}: {v}" for k, v in summary["status_counts"].items())
    console.print(escape(f"statuses: {counts}"), highlight=False)
    if summary.get("varied"):
        console.print(escape(f"varied: {summary['varied']}"), highlight=False)
    if wall_time_s is not None:
        wall = RUN_LABELS["wall_time_s"]
        console.print(escape(f"{wall.header}: {wall.fmt.format(wall_time_s)}"), highlight=False)
    print_next(run_dir, console)


def study_progress(total: int, compiling: bool = False):
    """``terminal.progress_bar`` over a study's ``total`` scenarios: ``update(done)``, None off a terminal."""
    return progress_bar(total, "Monte Carlo", compiling, counted=True)
