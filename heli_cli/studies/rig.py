"""Study step ``rig``: does the paper's guarantee survive the real rig, and up to which sample time?

The study (``experiments/rig.yaml``) runs controllers on ``rig=quanser`` over the
controller's sample time T_s and two sensor settings. Per run, as in the stress
study (``heli_cli.studies.stress``), the minimum envelope margin

    m = min over t and both axes of min(x1 - lower, upper - x1)   [rad]

on the *true* output, and the run *keeps the envelope* when it reached the
horizon with m > 0 and no time outside (a barrier controller that crosses stops
with ``barrier_crossed``). Per controller and sensor setting, "keeps it up to
T_s" is the largest swept T_s below the smallest failing one (every smaller
swept T_s kept it too, or the frontier says it is not monotone).

Writes into the study's ``figures/``: ``margin_vs_sample_time`` (PNG, PDF) and
``figure2_1khz`` (the Figure 2 layout of the 1 kHz runs, one line per
controller, sensors without noise); into its ``tables/``:
``sample_time_frontier.{md,csv}`` and ``claims.md``.
"""

from __future__ import annotations

import math

from heli_cli.sinks.markup import Raw, md_bold, md_escape, md_table
from heli_cli.sinks.run_folder import saturation_limits
from heli_cli.studies.runs import choice, load_jobs
from heli_cli.studies.stress import frontier, points

SAMPLE_KEY = "controller.sample_time"
#: The loop rate the lab runs (1 kHz) and the claim is judged at [s].
LAB_SAMPLE_TIME = 0.001


def rig_points(table):
    """One row per run: controller, sensors, sample_time [s], margin [rad], failed, status, time_outside [s]."""
    pts = points(table, SAMPLE_KEY)
    pts = pts.rename(columns={"variant": "controller", "severity": "sample_time"})
    pts.insert(1, "sensors", [choice(row, "sensors") or "ideal" for _, row in table.iterrows()])
    return pts


def sample_time_frontier(pts):
    """Per controller and sensor setting: margin and status at 1 kHz, kept up to, first failing T_s [s]."""
    import pandas as pd

    keyed = pts.assign(variant=pts["controller"] + " | " + pts["sensors"], severity=pts["sample_time"])
    fr = frontier(keyed).set_index("variant")
    rows = []
    for (name, sensors), group in keyed.groupby(["controller", "sensors"], sort=False):
        lab = group[(group["sample_time"] - LAB_SAMPLE_TIME).abs() < 1e-12]
        f = fr.loc[f"{name} | {sensors}"]
        rows.append({
            "controller": name, "sensors": sensors,
            "status_1khz": str(lab["status"].iloc[0]) if len(lab) else "",
            "margin_1khz": float(lab["margin"].iloc[0]) if len(lab) else math.nan,
            "keeps_1khz": bool(not lab["failed"].iloc[0]) if len(lab) else None,
            "kept_up_to": f.last_inside, "first_failure": f.first_failure,
            "failure_status": f.failure_status, "monotone": bool(f.monotone),
            "largest_swept": float(group["sample_time"].max()),
        })
    return pd.DataFrame(rows)


def _ms(seconds: float) -> str:
    return "--" if not math.isfinite(seconds) else f"{1e3 * seconds:g} ms"


def rig_claims(fr) -> str:
    """claims.md: the guarantee at 1 kHz, and per controller the largest sample time that keeps it."""
    lines = ["# The paper's controllers on the Quanser rig: claims", "",
             "Plant `quanser` (docs/rig.md), amplifiers +-24 V pitch / +-15 V yaw, encoders with a filtered-derivative "
             "rate estimate, the controller sampled at T_s with a zero-order hold and forward-Euler adaptation; "
             "the paper's gains as printed. A run keeps the envelope when it reaches the horizon with the true output "
             "strictly inside (minimum margin > 0, no time outside).", ""]
    full = fr[fr["controller"] == "full"]
    for _, r in full.iterrows():
        if r.keeps_1khz is None:
            continue
        verdict = "holds" if r.keeps_1khz else "does not hold"
        lines.append(f"- **The paper's guarantee (no envelope violation) {verdict} on the rig at 1 kHz** with "
                     f"sensors={r.sensors}: status {r.status_1khz}, minimum margin {r.margin_1khz:.4g} rad.")
    if not len(full):
        lines.append("- The full controller was not in this sweep: no verdict on the paper's guarantee.")
    rows = []
    for _, r in fr.iterrows():
        at_lab = "--" if r.keeps_1khz is None else ("inside" if r.keeps_1khz else Raw(f"{md_bold('leaves')} ({md_escape(r.status_1khz)})"))
        if not math.isfinite(r.first_failure):
            upto = f"every swept T_s (up to {_ms(r.largest_swept)})"
        elif math.isfinite(r.kept_up_to):
            upto = _ms(r.kept_up_to) + ("" if r.monotone else " (not monotone: keeps it again above)")
        else:
            upto = "none of the swept T_s"
        rows.append([r.controller, r.sensors, at_lab, f"{r.margin_1khz:.4g}", upto, _ms(r.first_failure), r.failure_status or "--"])
    lines += ["", md_table(["controller", "sensors", "at 1 kHz", "margin at 1 kHz [rad]", "keeps the envelope up to",
                            "first failing T_s", "status there"], rows)]
    return "\n".join(lines) + "\n"


def rig(context) -> None:
    """Write the margin figure, the 1 kHz Figure 2 layout, the frontier table and claims.md."""
    import typer

    from heli_cli.plots.figures import figure2
    from heli_cli.plots.rig import margin_vs_sample_time
    from heli_cli.sinks.figures import save_figure
    from heli_cli.sinks.files import write_text
    from heli_cli.tables import export

    table = context.table
    table = table[table["status"].isin(("ok", "diverged", "barrier_crossed", "solver_failed"))]
    if SAMPLE_KEY not in table.columns or not len(table):
        typer.echo(f"rig: no finished runs with {SAMPLE_KEY}; nothing to write")
        return
    out = context.out_dir
    pts = rig_points(table)
    fr = sample_time_frontier(pts)
    written = list(save_figure(margin_vs_sample_time(pts), context.figures_dir / "margin_vs_sample_time", ("png", "pdf")))
    lab = [job for job in load_jobs(table) if job.trajectory is not None
           and abs(float(job.row[SAMPLE_KEY]) - LAB_SAMPLE_TIME) < 1e-12 and choice(job.row, "sensors") in ("encoder", "")]
    if lab:
        fig = figure2([(f"{choice(j.row, 'controller')} ({j.trajectory.status})", j.trajectory) for j in lab],
                      limits=saturation_limits(lab[0].path), title="Quanser rig, 1 kHz loop, encoders without noise")
        written += save_figure(fig, context.figures_dir / "figure2_1khz", ("png", "pdf"))
    for fmt in ("md", "csv"):
        export.write(fr, out / f"sample_time_frontier.{fmt}", fmt, 4)
    write_text(out / "claims.md", rig_claims(fr))
    for path in [*written, out / "sample_time_frontier.md", out / "sample_time_frontier.csv", out / "claims.md"]:
        typer.echo(f"wrote {path}")
