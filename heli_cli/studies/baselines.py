"""Study step ``baselines``: one overlay figure per scenario, every controller of the sweep on it.

Writes ``baselines_<scenario>`` (PNG, PDF) into the study's ``figures/``, in the
Figure 2 layout with one line per controller; the reference and envelope are the
scenario's (the same for every controller).
"""

from __future__ import annotations

from heli_cli.sinks.run_folder import saturation_limits
from heli_cli.studies.runs import choice, load_jobs



def by_scenario(jobs) -> dict:
    """Scenario -> [(controller, job)] for the jobs with a trajectory, in sweep order."""
    groups: dict = {}
    for job in jobs:
        if job.trajectory is not None:
            groups.setdefault(choice(job.row, "scenario") or "paper", []).append((choice(job.row, "controller"), job))
    return groups


def baselines(context) -> None:
    import typer

    from heli_cli.plots.figures import figure2
    from heli_cli.sinks.figures import save_figure

    for scenario, runs in by_scenario(load_jobs(context.table)).items():
        fig = figure2([(f"{name} ({job.trajectory.status})", job.trajectory) for name, job in runs],
                      limits=saturation_limits(runs[0][1].path), title=f"Controllers under the same saturation: scenario={scenario}")
        for path in save_figure(fig, context.figures_dir / f"baselines_{scenario}", ("png", "pdf")):
            typer.echo(f"wrote {path}")
