"""`heli plot PATH ...`: the Figure 2 layout as PNG/PDF for a run, or a sweep's runs overlaid."""

from __future__ import annotations

import json
from pathlib import Path

import typer


def _run_folders(path: Path) -> list[Path]:
    if (path / "timeseries.parquet").is_file():
        return [path]
    import re

    def natural(p):
        return [int(s) if s.isdigit() else s for s in re.split(r"(\d+)", str(p))]

    return sorted((p.parent for p in path.rglob("timeseries.parquet")), key=natural)


def _label(run_dir: Path) -> str:
    try:
        overrides = json.loads((run_dir / "metrics.json").read_text()).get("overrides", [])
    except (OSError, ValueError):
        return run_dir.name
    from heli_cli.errors import overrides_label

    return overrides_label(overrides)


def _limits(run_dir: Path):
    from omegaconf import OmegaConf

    try:
        sat = OmegaConf.load(run_dir / ".hydra" / "config.yaml").saturation
    except (OSError, ValueError, AttributeError):
        return None
    return ([float(v) for v in sat.low], [float(v) for v in sat.high]) if sat.enabled else None


def plot(
    paths: list[Path] = typer.Argument(..., help="Run folders or sweep folders."),
    out: Path = typer.Option(None, "--out", help="Output path without suffix (default: <folder>/figure2)."),
    formats: str = typer.Option("png,pdf", "--format", help="Comma-separated: png, pdf, svg."),
) -> None:
    """Write the paper's Figure 2 layout: (a) x1 and envelope, (b) z1 and bounds, (c) u0, (d) u."""
    from heli_cli.cli.app import fail

    allowed = {"png", "pdf", "svg"}
    chosen = [f.strip() for f in formats.split(",") if f.strip()]
    if not chosen or set(chosen) - allowed:
        fail(f"--format: must be a comma-separated subset of png, pdf, svg, got {formats!r}")
    runs = []
    for path in paths:
        if not path.exists():
            fail(f"{path}: no such folder")
        found = _run_folders(path)
        if not found:
            fail(f"{path}: no run with timeseries.parquet found")
        runs += found
    import pandas as pd

    from heli_cli.plots.figures import figure2
    from heli_cli.sim.trajectory import Trajectory
    from heli_cli.sinks.figures import save_figure

    trajectories = [(_label(r), Trajectory.from_pandas(pd.read_parquet(r / "timeseries.parquet"))) for r in runs]
    title = trajectories[0][0] if len(runs) == 1 else f"{len(runs)} runs"
    fig = figure2(trajectories, limits=_limits(runs[0]), title=f"heli: {title}")
    target = out if out is not None else (paths[0] if paths[0].is_dir() else paths[0].parent) / "figure2"
    for written in save_figure(fig, target, chosen):
        typer.echo(str(written))
