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

The same step serves the rig's other studies, told apart by what they sweep:

- ``rig_frontier`` (``controller.at_sim_step`` swept with ``sensors``): the 2^3
  factorial of the three discretisation effects (zero-order hold, Euler
  adaptation, encoders); ``sample_time_effects.{md,csv}`` and ``claims.md`` say
  which of them sets the frontier;
- ``rig_rate_filter`` (``sensors.rate_discretisation`` swept): the frontier per
  discretisation of the encoders' rate filter, against forward Euler's
  stability limit 2 zeta / wc (heli_cli.model.sensors);
- ``rig_barrier`` (``disturbance.pulse_magnitude`` swept, one sample time): a
  scenario where the barrier acts; ``barrier.{md,csv}`` and ``claims.md``.

A claim says when the barrier did not act (full's margin equal to no_blf's) and
that the controller's model equals the plant (``controller/nominal=same``).
"""

from __future__ import annotations

import math

from heli_cli.sim.trajectory import STATUSES
from heli_cli.sinks.markup import Raw, md_bold, md_escape, md_table
from heli_cli.sinks.run_folder import saturation_limits
from heli_cli.studies.runs import choice, load_jobs
from heli_cli.studies.stress import frontier, points, swept_keys

SAMPLE_KEY = "controller.sample_time"
PULSE_KEY = "disturbance.pulse_magnitude"
#: The loop rate the lab runs (1 kHz) and the claim is judged at [s].
LAB_SAMPLE_TIME = 0.001
#: Swept keys that set a run's setting besides controller and T_s (one frontier each), and their column names.
SETTINGS = {"sensors": "sensors", "sensors.rate_discretisation": "rate_discretisation",
            "controller.at_sim_step": "at_sim_step"}
#: Margins closer than this [rad] mean the barrier did not act (full and no_blf the same).
SAME_MARGIN = 1e-3


def rig_points(table):
    """One row per run with a result: controller, sensors (and any other setting of ``SETTINGS`` in the table),
    sample_time [s], margin [rad], failed, status, time_outside [s], rmse_1, rmse_2 [rad] (pitch, yaw)."""
    from heli_cli.tables.collect import FAILED

    table = table[~table["status"].astype(str).isin(FAILED)]
    if SAMPLE_KEY not in table.columns:  # a study of one sample time, the rig's own (rig=quanser)
        table = table.assign(**{SAMPLE_KEY: LAB_SAMPLE_TIME})
    pts = points(table, SAMPLE_KEY)
    pts = pts.rename(columns={"variant": "controller", "severity": "sample_time"})
    pts.insert(1, "sensors", [_sensors(row) for _, row in table.iterrows()])
    for key, name in SETTINGS.items():
        if key != "sensors" and key in table.columns:
            pts[name] = [choice(row, key) for _, row in table.iterrows()]
    for axis in (1, 2):
        column = f"rmse_z1_{axis}"
        pts[f"rmse_{axis}"] = table[column].astype(float).to_numpy() if column in table.columns else math.nan
    return pts


def _sensors(row) -> str:
    """The run's sensors option: its own choice, else rig=quanser's (``conf/rig/quanser.yaml``: encoder), else ideal."""
    return choice(row, "sensors") or ("encoder" if choice(row, "rig") == "quanser" else "ideal")


def _settings(pts) -> list[str]:
    return [name for name in SETTINGS.values() if name in pts.columns]


def sample_time_frontier(pts):
    """Per controller and setting (sensors, ...): margin and status at 1 kHz, kept up to, first failing T_s [s],
    how it fails there (``failure``: barrier crossed, leaves the envelope, diverged)."""
    import pandas as pd

    settings = _settings(pts)
    label = pts["controller"].astype(str)
    for name in settings:
        label = label + " | " + pts[name].astype(str)
    keyed = pts.assign(variant=label, severity=pts["sample_time"])
    fr = frontier(keyed).set_index("variant")
    rows = []
    for values, group in keyed.groupby(["controller", *settings], sort=False):
        lab = group[(group["sample_time"] - LAB_SAMPLE_TIME).abs() < 1e-12]
        f = fr.loc[group["variant"].iloc[0]]
        failing = group[group["failed"].astype(bool) & (group["sample_time"] == f.first_failure)]
        rows.append({
            "controller": values[0], **dict(zip(settings, values[1:])),
            "status_1khz": str(lab["status"].iloc[0]) if len(lab) else "",
            "margin_1khz": float(lab["margin"].iloc[0]) if len(lab) else math.nan,
            "keeps_1khz": bool(not lab["failed"].iloc[0]) if len(lab) else None,
            "kept_up_to": f.last_inside, "first_failure": f.first_failure,
            "failure_status": f.failure_status, "failure": how_it_fails(failing.iloc[0]) if len(failing) else "",
            "monotone": bool(f.monotone), "largest_swept": float(group["sample_time"].max()),
        })
    return pd.DataFrame(rows)


def how_it_fails(point) -> str:
    """A failed run in words: its status alone would call a run that left the envelope and went on ``ok``."""
    if point["status"] == "barrier_crossed":
        return "barrier crossed (stopped)"
    if point["status"] == "diverged":
        return "diverged"
    if point["status"] != "ok":
        return str(point["status"])
    outside = float(point.get("time_outside", 0.0))
    return f"leaves the envelope ({outside:.3g} s outside)" if outside > 0 else "touches the envelope (margin <= 0)"


def _ms(seconds: float) -> str:
    return "--" if not math.isfinite(seconds) else f"{1e3 * seconds:g} ms"


HEADER = ("# The paper's controllers on the Quanser rig: claims", "",
          "Plant `quanser` (docs/rig.md), amplifiers +-24 V pitch / +-15 V yaw, the controller sampled at T_s with a "
          "zero-order hold and forward-Euler adaptation, the paper's gains as printed. **The controller's model equals "
          "the plant** (`controller/nominal=same`, Delta N = 0): the network has nothing to learn but the sampling "
          "error, and PD's and LQR's feedforward is exact. A run keeps the envelope when it reaches the horizon with "
          "the true output strictly inside (minimum margin > 0, no time outside).", "")


def _bracket(r) -> str:
    """Where the frontier lies on the swept grid: (kept up to, first failure]."""
    if not math.isfinite(r.first_failure):
        return f"beyond the grid (kept at every swept T_s, up to {_ms(r.largest_swept)})"
    low = _ms(r.kept_up_to) if math.isfinite(r.kept_up_to) else "0"
    return f"({low}, {_ms(r.first_failure)}]"


def _barrier_acted(fr, sensors: str) -> tuple[bool | None, float]:
    """Whether full's and no_blf's 1 kHz margins differ (the barrier acted), and no_blf's margin."""
    pick = fr[(fr["controller"] == "no_blf") & (fr["sensors"] == sensors)]
    full = fr[(fr["controller"] == "full") & (fr["sensors"] == sensors)]
    if not (len(pick) and len(full)) or not math.isfinite(pick["margin_1khz"].iloc[0]):
        return None, math.nan
    other = float(pick["margin_1khz"].iloc[0])
    return abs(float(full["margin_1khz"].iloc[0]) - other) >= SAME_MARGIN, other


def rig_claims(fr, gap: float | None = None) -> str:
    """claims.md: full at 1 kHz (and whether the barrier acted there), and per controller where the frontier lies.

    ``gap``: the envelope's own gap [rad], the smallest distance from the reference to a bound over the run
    (min of ka, kb), when known: a margin equal to it means the output stayed on its reference there."""
    lines = list(HEADER)
    full = fr[fr["controller"] == "full"]
    for _, r in full.iterrows():
        if r.keeps_1khz is None:
            continue
        verdict = "keeps the envelope" if r.keeps_1khz else "does not keep the envelope"
        text = (f"- **At 1 kHz the full controller {verdict}** with sensors={r.sensors}: status {r.status_1khz}, "
                f"minimum margin {r.margin_1khz:.4g} rad.")
        acted, other = _barrier_acted(fr, r.sensors)
        if acted is False:
            text += (f" **The barrier did not act:** no_blf, without it, has {other:.4g} rad (the same to "
                     f"{SAME_MARGIN:g} rad)")
            if gap is not None and abs(r.margin_1khz - gap) < 0.01:
                text += (f", and both are within 0.01 rad of the envelope's own gap (the reference's smallest distance "
                         f"to a bound, {gap:.4g} rad): the output stayed near its reference where the envelope is narrowest")
            text += ("; with the exact model this checks that sampling, quantisation and the rate filter leave the "
                     "loop on its reference, not the paper's guarantee.")
        elif acted:
            text += f" no_blf has {other:.4g} rad: the barrier changed the margin."
        lines.append(text)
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
        rows.append([r.controller, r.sensors, at_lab, f"{r.margin_1khz:.4g}", upto, _ms(r.first_failure),
                     r.failure or "--", _bracket(r)])
    lines += ["", md_table(["controller", "sensors", "at 1 kHz", "margin at 1 kHz [rad]", "keeps the envelope up to",
                            "first failing swept T_s", "how it fails there", "frontier on this grid"], rows),
              "", "The frontier is bracketed by the swept grid: (largest swept T_s kept, first failing swept T_s]; "
              "a finer grid narrows it (the gain sweep, docs/rig.md, runs sample times between these)."]
    return "\n".join(lines) + "\n"


#: The factorial's runs by effect: (sensors, at_sim_step) -> which of the three discretisation effects are on.
EFFECT_PARTS = ("zero-order hold", "Euler adaptation", "encoders")


def effects_on(sensors: str, at_sim_step: str) -> tuple[bool, bool, bool]:
    """(hold over T_s, adaptation over T_s, encoders) on, from a run's sensors and controller.at_sim_step."""
    parts = at_sim_step.strip("[]").replace(" ", "").split(",") if at_sim_step.strip("[]") else []
    return "hold" not in parts, "adaptation" not in parts, sensors != "ideal"


def effects_table(fr):
    """The factorial's frontier, one row per combination of effects (on = at T_s), all three first."""
    import pandas as pd

    rows = []
    for _, r in fr.iterrows():
        on = effects_on(r.sensors, r.at_sim_step)
        rows.append({"controller": r.controller, "effects_on": " + ".join(p for p, o in zip(EFFECT_PARTS, on) if o) or "none",
                     "hold": "T_s" if on[0] else "sim.dt", "adaptation": "T_s" if on[1] else "sim.dt",
                     "measurement": "encoders at T_s" if on[2] else "exact state", "n_on": sum(on),
                     "kept_up_to": r.kept_up_to, "first_failure": r.first_failure, "failure": r.failure,
                     "largest_swept": r.largest_swept})
    table = pd.DataFrame(rows)
    return table.sort_values(["controller", "n_on"], ascending=[True, False], kind="stable").reset_index(drop=True)


def effects_claims(table) -> str:
    """Which of the three effects sets the frontier: each alone against all three together."""
    lines = ["# The rig's sample-time frontier taken apart: claims", "",
             "Plant `quanser`, the paper's gains, the controller's model equal to the plant. Each discretisation effect "
             "on (at T_s) or off (at every sim.dt step, or the exact state for the encoders); the frontier is the "
             "first failing swept T_s, bracketed by the largest one kept. docs/rig.md, \"The frontier taken apart\".", ""]
    for name, group in table.groupby("controller", sort=False):
        by = {r.effects_on: r for _, r in group.iterrows()}
        every = by.get(" + ".join(EFFECT_PARTS))
        alone = {p: by.get(p) for p in EFFECT_PARTS}
        if every is None or any(v is None for v in alone.values()):
            lines.append(f"- {name}: the factorial is incomplete here; no verdict.")
            continue
        first = {p: r.first_failure if math.isfinite(r.first_failure) else math.inf for p, r in alone.items()}
        smallest = min(first.values())
        setters = [p for p, v in first.items() if v == smallest]
        all_first = every.first_failure if math.isfinite(every.first_failure) else math.inf
        each = "; ".join(f"{p} alone {_bracket_row(alone[p])}" for p in EFFECT_PARTS)
        if all_first == smallest and math.isfinite(smallest):
            verdict = (f"**the {' and the '.join(setters)} set{'s' if len(setters) == 1 else ''} the frontier**: alone "
                       f"{'it fails' if len(setters) == 1 else 'each fails'} at the same swept T_s as all three together")
        elif all_first < smallest and math.isfinite(smallest) and len(setters) == 1:
            first_of = {r.effects_on: (r.first_failure if math.isfinite(r.first_failure) else math.inf)
                        for _, r in group.iterrows()}
            partners = [p for p in EFFECT_PARTS if p != setters[0]
                        and first_of.get(" + ".join(q for q in EFFECT_PARTS if q in (p, setters[0]))) == all_first]
            without = by.get(" + ".join(p for p in EFFECT_PARTS if p != setters[0]))
            verdict = f"**the {setters[0]} set the frontier**: alone {'they come' if setters[0].endswith('s') else 'it comes'} closest"
            if partners:
                verdict += f"; with the {' or the '.join(partners)} they fail where all three do"
            if without is not None:
                verdict += f"; without them (the other two on) the loop {_bracket_row(without)}"
        elif all_first < smallest:
            verdict = ("**no single effect sets the frontier**: each alone keeps the envelope beyond the T_s where all "
                       "three together fail (they add up)")
        else:
            verdict = (f"the {' and the '.join(setters)} alone fail{'s' if len(setters) == 1 else ''} earlier than all "
                       "three together (the others relieve it)")
        lines.append(f"- {name}: all three on: {_bracket_row(every)}; {each}. Verdict: {verdict}.")
    rows = [[r.controller, r.effects_on, r.hold, r.adaptation, r.measurement, _ms(r.kept_up_to), _ms(r.first_failure),
             r.failure or "--", _bracket_row(r)] for _, r in table.iterrows()]
    lines += ["", md_table(["controller", "effects at T_s", "hold", "adaptation", "measurement", "kept up to",
                            "first failing swept T_s", "how it fails there", "frontier on this grid"], rows)]
    return "\n".join(lines) + "\n"


def _bracket_row(r) -> str:
    if not math.isfinite(r.first_failure):
        return f"keeps it at every swept T_s (up to {_ms(r.largest_swept)})"
    low = _ms(r.kept_up_to) if math.isfinite(r.kept_up_to) else "0"
    return f"fails in ({low}, {_ms(r.first_failure)}]"


def rate_filter_claims(fr, cutoff_hz: float, damping: float) -> str:
    """The frontier per discretisation of the rate filter, against forward Euler's limit 2 zeta / wc."""
    limit = 2.0 * damping / (2.0 * math.pi * cutoff_hz)
    lines = ["# The encoders' rate filter as the target runs it: claims", "",
             f"The lab's filter ({cutoff_hz:g} Hz, damping {damping:g}) discretised at T_s: `exact` (zero-order hold, "
             f"heli's default), `euler` (a continuous block under a fixed-step ode1 solver: its poles 1 + T_s s_i leave "
             f"the unit circle at T_s = 2 zeta / wc = {1e3 * limit:.4g} ms), `tustin` (bilinear). Full controller, "
             "the paper's gains, the controller's model equal to the plant.", ""]
    for _, r in fr.iterrows():
        line = f"- {r.controller}, {r.rate_discretisation}: {_bracket_row(r)}"
        if r.rate_discretisation == "euler" and math.isfinite(r.first_failure):
            around = (r.kept_up_to < limit <= r.first_failure) if math.isfinite(r.kept_up_to) else r.first_failure >= limit
            line += (f" ({r.failure}); its stability limit {1e3 * limit:.4g} ms lies "
                     + ("inside this bracket: **the filter's own instability sets the frontier**" if around else
                        "outside this bracket: the frontier is not the filter's instability"))
        lines.append(line + ".")
    rows = [[r.controller, r.rate_discretisation, _ms(r.kept_up_to), _ms(r.first_failure), r.failure or "--"]
            for _, r in fr.iterrows()]
    lines += ["", md_table(["controller", "rate filter", "kept up to", "first failing swept T_s", "how it fails there"], rows)]
    return "\n".join(lines) + "\n"


def barrier_points(table):
    """The barrier study's runs: controller, pulse [rad/s^2], margin [rad], failed, status, time outside [s]."""
    pts = rig_points(table)
    pts["pulse"] = [float(choice(row, PULSE_KEY) or 0.0) for _, row in
                    table[~table["status"].astype(str).isin(_failed_statuses())].iterrows()]
    return pts


def _failed_statuses():
    from heli_cli.tables.collect import FAILED

    return FAILED


def barrier_claims(pts) -> str:
    """Where the barrier acts: pulses at which no_blf leaves the envelope and full keeps it, and where they agree."""
    lines = ["# A rig scenario in which the barrier acts: claims", "",
             "Plant `quanser` at 1 kHz with encoders, the paper's gains, the controller's model equal to the plant; the "
             "pitch lower bound raised by 0.08 rad (0.02 rad of gap at t = 3 pi) and a pitch pulse of the given "
             "magnitude for 1 s around t = 3 pi (docs/rig.md).", ""]
    full, weak = pts[pts["controller"] == "full"].set_index("pulse"), pts[pts["controller"] == "no_blf"].set_index("pulse")
    for pulse in sorted(set(full.index) & set(weak.index)):
        f, w = full.loc[pulse], weak.loc[pulse]
        if not f.failed and w.failed:
            lines.append(f"- **The barrier acts at a pulse of {pulse:g} rad/s^2:** no_blf {how_it_fails(w)} "
                         f"(margin {w.margin:.3g} rad), full keeps the envelope (margin {f.margin:.3g} rad).")
        elif not f.failed and not w.failed and abs(f.margin - w.margin) < SAME_MARGIN:
            lines.append(f"- At {pulse:g} rad/s^2 the barrier does not act: full {f.margin:.4g} rad, no_blf "
                         f"{w.margin:.4g} rad (the same to {SAME_MARGIN:g} rad).")
        elif not f.failed and not w.failed:
            lines.append(f"- At {pulse:g} rad/s^2 both keep the envelope and the barrier acts on the margin: full "
                         f"{f.margin:.4g} rad, no_blf {w.margin:.4g} rad.")
        elif f.failed and w.failed:
            lines.append(f"- At {pulse:g} rad/s^2 both fail: full {how_it_fails(f)}, no_blf {how_it_fails(w)}.")
        else:
            lines.append(f"- At {pulse:g} rad/s^2 full fails ({how_it_fails(f)}) where no_blf keeps the envelope.")
    rows = [[r.controller, f"{r.pulse:g}", r.status, f"{r.margin:.4g}", f"{r.time_outside:.3g}",
             how_it_fails(r) if r.failed else "keeps it"] for _, r in pts.sort_values(["controller", "pulse"]).iterrows()]
    lines += ["", md_table(["controller", "pulse [rad/s^2]", "status", "minimum margin [rad]", "time outside [s]", "verdict"], rows)]
    return "\n".join(lines) + "\n"


def envelope_gap(job) -> float:
    """The envelope's own gap over a run [rad]: min over t and both axes of ka = x_d - lower, kb = upper - x_d."""
    import numpy as np

    return float(min(np.min(job.trajectory["ka"]), np.min(job.trajectory["kb"])))


def rig(context) -> None:
    """Write the margin figure, the 1 kHz Figure 2 layout, the frontier table and claims.md (or, for the rig's
    other studies, their tables and claims: module docstring)."""
    import typer

    from heli_cli.sinks.files import write_text
    from heli_cli.tables import export

    table = context.table
    table = table[table["status"].isin(STATUSES)]
    swept = set(swept_keys(context.study.overrides))
    out = context.out_dir
    if PULSE_KEY in swept and len(table):
        pts = barrier_points(table)
        columns = ["controller", "pulse", "status", "margin", "failed", "time_outside", "rmse_1", "rmse_2"]
        written = [export.write(pts[columns], out / f"barrier.{fmt}", fmt, 4) for fmt in ("md", "csv")]
        write_text(out / "claims.md", barrier_claims(pts))
        for path in [*written, out / "claims.md"]:
            typer.echo(f"wrote {path}")
        return
    if SAMPLE_KEY not in table.columns or not len(table):
        typer.echo(f"rig: no finished runs with {SAMPLE_KEY}; nothing to write")
        return
    pts = rig_points(table)
    fr = sample_time_frontier(pts)
    if "controller.at_sim_step" in swept:
        effects = effects_table(fr)
        written = [export.write(effects, out / f"sample_time_effects.{fmt}", fmt, 4) for fmt in ("md", "csv")]
        write_text(out / "claims.md", effects_claims(effects))
        for path in [*written, out / "claims.md"]:
            typer.echo(f"wrote {path}")
        return
    if "sensors.rate_discretisation" in swept:
        from heli_cli.model.quanser import RATE_FILTER

        written = [export.write(fr, out / f"rate_filter_frontier.{fmt}", fmt, 4) for fmt in ("md", "csv")]
        write_text(out / "claims.md", rate_filter_claims(fr, *RATE_FILTER))
        for path in [*written, out / "claims.md"]:
            typer.echo(f"wrote {path}")
        return
    from heli_cli.plots.figures import figure2
    from heli_cli.plots.rig import margin_vs_sample_time
    from heli_cli.sinks.figures import save_figure

    written = list(save_figure(margin_vs_sample_time(pts), context.figures_dir / "margin_vs_sample_time", ("png", "pdf")))
    lab = [job for job in load_jobs(table) if job.trajectory is not None
           and abs(float(job.row[SAMPLE_KEY]) - LAB_SAMPLE_TIME) < 1e-12 and choice(job.row, "sensors") in ("encoder", "")]
    if lab:
        fig = figure2([(f"{choice(j.row, 'controller')} ({j.trajectory.status})", j.trajectory) for j in lab],
                      limits=saturation_limits(lab[0].path), title="Quanser rig, 1 kHz loop, encoders without noise")
        written += save_figure(fig, context.figures_dir / "figure2_1khz", ("png", "pdf"))
    for fmt in ("md", "csv"):
        export.write(fr, out / f"sample_time_frontier.{fmt}", fmt, 4)
    write_text(out / "claims.md", rig_claims(fr, envelope_gap(lab[0]) if lab else None))
    for path in [*written, out / "sample_time_frontier.md", out / "sample_time_frontier.csv", out / "claims.md"]:
        typer.echo(f"wrote {path}")
