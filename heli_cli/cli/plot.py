"""`heli plot PATH ...`: the Figure 2 layout as PNG/PDF for a run, or a sweep's runs overlaid."""

from __future__ import annotations

from pathlib import Path

import typer

from heli_cli.sinks.run_folder import TIMESERIES


def _run_folders(path: Path) -> list[Path]:
    from heli_cli.cli.common import natural
    from heli_cli.sinks.run_folder import has_timeseries

    if has_timeseries(path):
        return [path]
    return sorted((p.parent for p in path.rglob(TIMESERIES) if p.is_file()), key=natural)


def _overrides(run_dir: Path) -> list[str] | None:
    """The run's overrides from metrics.json, or None (missing or damaged)."""
    from heli_cli.sinks.run_folder import read_metrics, usable

    payload = read_metrics(run_dir)
    if not usable(payload) or not isinstance(payload.get("overrides"), list):
        return None
    return [str(o) for o in payload["overrides"]]


def _labels(run_dirs: list[Path]) -> tuple[list[str], str]:
    """Legend labels (only the overrides that differ between the runs) and the line they share;
    a run without readable overrides is named by its folder."""
    from heli_cli.plots.style import differing_overrides

    found = [_overrides(d) for d in run_dirs]
    readable = [o for o in found if o is not None]  # an unreadable run must not make every key "differ"
    labels, shared = differing_overrides(readable)
    named = iter(labels if len(run_dirs) > 1 else ["simulated"])
    return [next(named) if o is not None else d.name for o, d in zip(found, run_dirs)], shared


def _swept(run_dirs: list[Path]) -> tuple[str, list[float]] | None:
    """The one numeric key the runs differ in, with each run's value (``style.swept_value``); None if a run's
    overrides are unreadable or the runs differ otherwise."""
    from heli_cli.plots.style import swept_value

    found = [_overrides(d) for d in run_dirs]
    return None if any(o is None for o in found) else swept_value(found)


def _trajectory(run_dir: Path):
    """The run's recorded Trajectory, or the reason it cannot be read (a truncated or edited file)."""
    from heli_cli.sim.trajectory import Trajectory
    from heli_cli.sinks.run_folder import read_timeseries

    try:
        return Trajectory.from_pandas(read_timeseries(run_dir)), None
    except Exception as exc:  # pyarrow raises its own types for a damaged file; any of them means unreadable
        return None, f"{type(exc).__name__}: {str(exc).splitlines()[0][:160] if str(exc) else ''}"


def plot(
    paths: list[Path] = typer.Argument(..., help="Run folders or sweep folders."),
    out: Path = typer.Option(None, "--out", help="Output path without suffix (default: <folder>/figure2, "
                       "which replaces only a figure heli wrote)."),
    formats: str = typer.Option("png,pdf", "--format", help="Comma-separated: png, pdf, svg."),
    width: str = typer.Option("double", "--width",
                              help="Print width: double (7 in, the text width of a two-column paper) or single (3.5 in, one column)."),
    dpi: int = typer.Option(200, "--dpi", help="Resolution of the PNG in dots per inch, 50-1200 (PDF and SVG are vector)."),
) -> None:
    """Write the paper's Figure 2 layout: x1 and envelope, z1 and bounds, u0, u ((a)-(d) pitch, (e)-(h) yaw),
    at print size (fonts >= 8 pt); a sweep's runs overlaid, the legend showing only the overrides that differ
    (more than 8 runs: coloured by the swept value on a colour bar)."""
    from heli_cli.cli.common import fail
    from heli_cli.plots.style import WIDTHS

    allowed = {"png", "pdf", "svg"}
    chosen = [f.strip() for f in formats.split(",") if f.strip()]
    if not chosen or set(chosen) - allowed:
        fail(f"--format: must be a comma-separated subset of png, pdf, svg, got {formats!r}")
    if width not in WIDTHS:
        fail(f"--width: must be one of {', '.join(WIDTHS)}, got {width!r}")
    if not 50 <= dpi <= 1200:
        fail(f"--dpi: must be in 50..1200, got {dpi}")
    runs = []
    for path in paths:
        if not path.exists():
            fail(f"{path}: no such folder")
        found = _run_folders(path)
        if not found:
            fail(f"{path}: no run with {TIMESERIES} found")
        runs += found
    import os

    from heli_cli.errors import KeyedError
    from heli_cli.sinks.figures import made_by_heli
    from heli_cli.sinks.files import output_target

    target = out if out is not None else (paths[0] if paths[0].is_dir() else paths[0].parent) / "figure2"
    try:
        for fmt in chosen:
            output_target(Path(target).with_suffix(f".{fmt}"), "--out")
    except KeyedError as exc:
        fail(str(exc))
    for fmt in chosen if out is None else ():  # the default name in a run folder replaces only heli's own figure
        default = Path(target).with_suffix(f".{fmt}")
        if os.path.lexists(default) and not made_by_heli(default):
            fail(f"--out: {default} exists and heli did not write it; nothing written "
                 "(give --out PATH to write the figure elsewhere)")
    trajectories, readable, problems = [], [], []
    for run_dir in runs:
        traj, problem = _trajectory(run_dir)
        if traj is None:
            problems.append(f"{run_dir}: {TIMESERIES} unreadable, skipped ({problem})")
            continue
        trajectories.append(traj)
        readable.append(run_dir)
    if not trajectories:
        fail(f"{paths[0]}: no readable {TIMESERIES} ({len(runs)} found, every one damaged; first: {problems[0]})")
    for problem in problems:
        typer.echo(f"heli: warning: {problem}", err=True)
    from heli_cli.plots.figures import figure2
    from heli_cli.sinks.figures import save_figure
    from heli_cli.sinks.run_folder import saturation_limits

    labels, shared = _labels(readable)
    fig = figure2(list(zip(labels, trajectories)), limits=saturation_limits(readable[0]), title=shared or None, width=width,
                  swept=_swept(readable))
    try:
        written = save_figure(fig, target, chosen, dpi=dpi)
    except KeyedError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"--out: cannot write {target}: {exc.strerror or exc}")
    for path in written:
        typer.echo(str(path))
