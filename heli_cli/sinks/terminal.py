"""Terminal output: the run summary table and a progress bar (only on a terminal)."""

from __future__ import annotations

import sys
from contextlib import contextmanager

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from heli_cli.metrics.labels import LABELS, SUMMARY

#: (metric, header, format) of the summary's per-axis rows.
ROWS = tuple((name, LABELS[name].header, LABELS[name].fmt) for name in SUMMARY)


def _fmt(fmt: str, value) -> str:
    return "-" if value is None else fmt.format(value)


def print_summary(metrics: dict, title: str, run_dir: str, console: Console | None = None) -> None:
    """A compact per-axis table of the headline metrics."""
    console = console or Console()
    table = Table(title=escape(title), caption=escape(f"status: {metrics['status']} at t = {metrics['t_end']:.3f} s · {run_dir}"))
    table.add_column("metric")
    table.add_column("pitch (1)", justify="right")
    table.add_column("yaw (2)", justify="right")
    for key, label, fmt in ROWS:
        table.add_row(escape(label), _fmt(fmt, metrics.get(f"{key}_1")), _fmt(fmt, metrics.get(f"{key}_2")))
    table.add_row("peak / final ||What||_F", _fmt("{:.4g}", metrics["W_norm_peak"]), _fmt("{:.4g}", metrics["W_norm_final"]))
    table.add_row("peak / final Dhat", _fmt("{:.4g}", metrics["Dhat_peak"]), _fmt("{:.4g}", metrics["Dhat_final"]))
    console.print(table)


def note_compiling() -> None:
    """On a terminal: say why the first run after an install pauses."""
    if sys.stderr.isatty():
        Console(stderr=True, highlight=False).print("compiling the simulation kernel (first run after installing, 3-9 s; cached afterwards)")


@contextmanager
def progress_bar(total: float, description: str):
    """Yield ``update(t)`` that advances a bar to simulated time t [s]; silent off a terminal."""
    if not sys.stderr.isatty():
        yield None
        return
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed:.1f}/{task.total:.0f} s"),
                  TimeRemainingColumn(), console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=total)
        yield lambda t: bar.update(task, completed=t)
