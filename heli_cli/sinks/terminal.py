"""Terminal output: the run summary, the commands that come next, and progress (only on a terminal)."""

from __future__ import annotations

import shlex
import sys
from contextlib import contextmanager
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from heli_cli.metrics.labels import LABELS, RUN_LABELS, SUMMARY, SUMMARY_RUN
from heli_cli.sinks.run_folder import METRICS, RECORDING, has_timeseries, is_sweep

#: (metric, label with unit, format) of the summary's per-axis rows (a pitch and a yaw value).
ROWS = tuple((name, LABELS[name].header, LABELS[name].fmt) for name in SUMMARY)
#: (value, label with unit, format) of the summary's one-value rows.
RUN_ROWS = tuple((name, RUN_LABELS[name].header, RUN_LABELS[name].fmt) for name in SUMMARY_RUN)


def value_text(fmt: str, value) -> str:
    """A value, or ``-`` when there is none (None, NaN: e.g. no settle window inside the horizon)."""
    return "-" if value is None or value != value else fmt.format(value)


def pasteable(path: str | Path) -> str:
    """``path`` as the user can paste it into a shell: relative to the working directory when inside it, quoted if needed."""
    path = Path(path)
    try:
        path = path.absolute().relative_to(Path.cwd())
    except ValueError:
        pass
    return shlex.quote(str(path))


def next_commands(folder: str | Path) -> list[str]:
    """The heli commands that apply to a finished run or sweep folder: ``heli view`` (a recording),
    ``heli plot`` (a time series), ``heli table`` (metrics); for a sweep, what any of its jobs holds."""
    folder, where = Path(folder), pasteable(folder)
    jobs = [p for p in folder.iterdir() if p.is_dir()] if is_sweep(folder) else [folder]
    commands = []
    if any((job / RECORDING).is_file() for job in jobs):
        commands.append(f"heli view {where}")
    if any(has_timeseries(job) for job in jobs):
        commands.append(f"heli plot {where}")
    if any((job / METRICS).is_file() for job in jobs):
        commands.append(f"heli table {where}")
    return commands


def print_next(folder: str | Path, console: Console, folder_line: bool = True) -> None:
    """The folder (``folder_line``), then one paste-able command a line (no comment after it: zsh would pass it on)."""
    if folder_line:
        console.print(escape(f"run folder: {pasteable(folder)}"), highlight=False, soft_wrap=True)
    commands = next_commands(folder)
    if commands:
        console.print("next:", highlight=False)
        for command in commands:
            console.print(escape(f"  {command}"), highlight=False, soft_wrap=True)


def summary_tables(metrics: dict, title: str, wall_time_s: float | None = None) -> tuple[Table, Table]:
    """The per-axis table (metric, pitch (1), yaw (2)) and the table of values the run has once (metric, value).

    Every metric's label carries its unit (``metrics/labels.py``).
    """
    width = max(len(label) for _, label, _ in ROWS + RUN_ROWS)
    axes = Table(title=escape(title))
    axes.add_column("metric", min_width=width)
    axes.add_column("pitch (1)", justify="right")
    axes.add_column("yaw (2)", justify="right")
    for key, label, fmt in ROWS:
        axes.add_row(escape(label), value_text(fmt, metrics.get(f"{key}_1")), value_text(fmt, metrics.get(f"{key}_2")))
    run = Table()
    run.add_column("metric", min_width=width)
    run.add_column("value", justify="right")
    run.add_row("status", escape(str(metrics.get("status", "-"))))
    values = {**metrics, "wall_time_s": wall_time_s}
    for key, label, fmt in RUN_ROWS:
        run.add_row(escape(label), value_text(fmt, values.get(key)))
    return axes, run


def print_summary(metrics: dict, title: str, run_dir: str, console: Console | None = None,
                  wall_time_s: float | None = None, loop: str | None = None) -> None:
    """The run's summary: per-axis metrics, the values it has once, how the loop ran (``loop``: the line of
    ``config.loop_text``, None for the paper's loop), its folder and the commands that come next."""
    console = console or Console()
    for table in summary_tables(metrics, title, wall_time_s):
        console.print(table)
    if loop:
        console.print(escape(loop), highlight=False, soft_wrap=True)
    print_next(run_dir, console)


#: The progress label while numba compiles the kernel (the first run after an install; cached afterwards).
COMPILING = "compiling the kernel (first run, 3-9 s)"


@contextmanager
def progress_bar(total: float, description: str, compiling: bool = False, counted: bool = False):
    """Yield ``update(t)`` that advances a bar to simulated time t [s] (``counted``: to t of ``total`` steps, the
    scenarios of a Monte Carlo study); silent off a terminal (yields None).

    ``compiling``: the kernel compiles inside the first simulation call, so the
    bar says so (``COMPILING``, a spinner turning) until the first update, which
    switches the label to ``description``.
    """
    if not sys.stderr.isatty():
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeRemainingColumn

    done = MofNCompleteColumn() if counted else TextColumn("{task.completed:.1f}/{task.total:.0f} s")
    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), done, TimeRemainingColumn(),
                  console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(COMPILING if compiling else description, total=total)
        yield lambda t: bar.update(task, completed=t, description=description)


@contextmanager
def count_bar(total: int, description: str):
    """Yield ``advance()`` that moves a bar of ``total`` steps (jobs) one step on; a no-op off a terminal."""
    if not sys.stderr.isatty():
        yield lambda: None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeRemainingColumn

    with Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeRemainingColumn(), console=Console(stderr=True), transient=True) as bar:
        task = bar.add_task(description, total=total)
        yield lambda: bar.advance(task)
