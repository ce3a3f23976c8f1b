"""Study step ``paper``: the paper's Figures 2-4 and the claims of Section 4 from a Cases 1-3 sweep.

Writes ``figure2``, ``figure3``, ``figure4`` (PNG and PDF, one per case found in the
sweep, 7 in wide) into the study's ``figures/`` and ``claims.md`` into its ``tables/``
(one line per claim of
``heli_cli.studies.claims``, with verdict, evidence and reason). The comparison table of the
three cases is the study's own table (``experiments/paper.yaml``). Everything is
computed from the recorded runs.
"""

from __future__ import annotations

from pathlib import Path

from heli_cli.sinks.run_folder import saturation_limits
from heli_cli.studies.runs import choice, load_jobs

#: Limits drawn for Case 3, which runs without saturation: those of Cases 1-2 [V].
CASE3_LIMITS = ([-24.0, -24.0], [24.0, 24.0])


def cases(jobs) -> dict:
    """Case ("1", "2", "3") -> the first job with a trajectory for it."""
    found = {}
    for job in jobs:
        case = choice(job.row, "case")
        if case in ("1", "2", "3") and job.trajectory is not None and case not in found:
            found[case] = job
    return found


def claims_report(by_case: dict, sweep_dir) -> str:
    """``claims.md``: one table row per claim, or the reason it cannot be checked."""
    from heli_cli.studies.claims import check_claims, claims_markdown

    header = ["# Claims of Section 4, checked against the simulated runs", "",
              f"Computed by `heli experiment paper` (step `paper`) from the sweep `{'/'.join(Path(sweep_dir).parts[-2:])}`; "
              "horizons: " + ", ".join(f"Case {c} {job.trajectory.t_end:g} s ({job.trajectory.status})"
                                       for c, job in sorted(by_case.items())) + "."]
    missing = [c for c in ("1", "2", "3") if c not in by_case]
    if missing:
        return "\n".join(header + ["", f"Not checked: no recorded run for case {', '.join(missing)}."]) + "\n"
    claims = check_claims(by_case["1"].trajectory, by_case["2"].trajectory, by_case["3"].trajectory)
    return claims_markdown(claims, header="\n".join(header))


def paper(context) -> None:
    """Write the figures of Cases 1-3 into ``<sweep>/figures`` and ``claims.md`` into ``<sweep>/tables``."""
    import typer

    from heli_cli.plots.paper import CASE_FIGURES, case_figure
    from heli_cli.sinks.figures import save_figure
    from heli_cli.sinks.files import write_text

    out = context.out_dir
    by_case = cases(load_jobs(context.table))
    for case, job in sorted(by_case.items()):
        limits = saturation_limits(job.path) or CASE3_LIMITS
        stem = CASE_FIGURES[case][0]
        for path in save_figure(case_figure(case, job.trajectory, limits), context.figures_dir / stem, ("png", "pdf")):
            typer.echo(f"wrote {path}")
    write_text(out / "claims.md", claims_report(by_case, context.sweep_dir))
    typer.echo(f"wrote {out / 'claims.md'}")
