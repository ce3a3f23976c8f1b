"""Study step ``stress``: minimum envelope margin against a severity knob, and the frontier.

The study (``experiments/stress.yaml``) sweeps controller variants against one
severity knob (by default ``disturbance.pulse_magnitude`` of ``scenario=stress``).
For each run the *minimum envelope margin* is

    m = min over t and both axes of min(x1 - lower, upper - x1)   [rad],

negative when the output left the envelope. A run *fails* when it left the
envelope (m <= 0 or time outside > 0) or did not reach the horizon (a barrier
controller stops with ``barrier_crossed`` at the crossing, where m ~ 0). The
*frontier* of a variant is first bracketed on the swept grid (the smallest
failing severity and the largest one below it that did not fail), then located
by bisection inside that bracket, re-running the failing job's config with only
the severity changed, until the bracket is at most ``BISECTION_TOL`` wide.
The severity may be swept as a list, or with Hydra's ``range()`` / ``choice()``.
A second swept key before the severity (e.g. an envelope offset) groups the
runs: one frontier per controller and value of that key.

As an independent check, ``pulse_feasibility_bound`` computes from the plant model
alone the largest pulse that any input within the limits could reject while the
output stays on the reference; beyond it the constraint can be kept only with the
envelope's slack.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from heli_cli.overrides import key_of, value_of
from heli_cli.sim.trajectory import STATUSES
from heli_cli.sinks.markup import md_bold, md_table
from heli_cli.sinks.run_folder import load_config_snapshot
from heli_cli.studies.claims import CLAIM_COLUMNS

MARGIN_COLUMNS = ("min_margin_lower_1", "min_margin_lower_2", "min_margin_upper_1", "min_margin_upper_2")
VARIANT_KEY = "controller"
#: Width [severity units, rad/s^2 for a pulse] to which bisection narrows each frontier bracket.
BISECTION_TOL = 0.05
#: At most this many bisection runs per variant (a bracket of 1e3 tolerances needs 10).
BISECTION_MAX_RUNS = 20


def swept_keys(overrides) -> list[str]:
    """Keys an override list sweeps, in order: a list ``a,b``, ``range()``, ``choice()``, ``interval()``, ...

    Hydra's own override parser decides; text it cannot parse falls back to counting
    commas outside brackets.
    """
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        return [o.key_or_group for o in OverridesParser.create().parse_overrides(list(overrides)) if o.is_sweep_override()]
    except Exception:  # not Hydra syntax: the plain reading below
        pass
    keys = []
    for text in overrides:
        depth, commas = 0, 0
        for ch in value_of(text) or "":
            if ch in "[(":
                depth += 1
            elif ch in "])":
                depth -= 1
            elif ch == "," and depth == 0:
                commas += 1
        if commas:
            keys.append(key_of(text))
    return keys


def points(table, severity_key: str, variant_key: str = VARIANT_KEY):
    """One row per run with a result: variant, severity, margin [rad], failed, status, time outside [s].

    Jobs without one (``error``, ``missing``, ``corrupt``) say nothing about the controller and are left out.
    """
    import pandas as pd

    from heli_cli.tables.collect import FAILED

    table = table[~table["status"].astype(str).isin(FAILED)]
    margin = table[list(MARGIN_COLUMNS)].astype(float).min(axis=1)
    outside = table[["time_outside_1", "time_outside_2"]].astype(float).sum(axis=1)
    status = table["status"].astype(str)
    failed = (status != "ok") | (margin <= 0) | (outside > 0)
    return pd.DataFrame({
        "variant": table[variant_key].astype(str).str.strip("'\"").to_numpy(),
        "severity": pd.to_numeric(table[severity_key]).astype(float).to_numpy(),
        "margin": margin.to_numpy(), "failed": failed.to_numpy(), "status": status.to_numpy(),
        "time_outside": outside.to_numpy(),
    })


def frontier(pts):
    """Per variant: ``last_inside`` (largest severity below the first failure), ``first_failure``
    (smallest failing severity, NaN if none), its status, ``estimate`` (severity where the margin
    crosses 0, linear between the two) and ``monotone`` (no pass above the first failure)."""
    import pandas as pd

    rows = []
    for variant, group in pts.groupby("variant", sort=False):
        group = group.sort_values("severity")
        fails = group[group["failed"]]
        first = float(fails["severity"].iloc[0]) if len(fails) else math.nan
        below = group[group["severity"] < first] if len(fails) else group
        last = float(below["severity"].iloc[-1]) if len(below) else math.nan
        estimate = math.nan
        if len(fails) and len(below):
            m0, m1 = float(below["margin"].iloc[-1]), float(fails["margin"].iloc[0])
            estimate = last + (first - last) * (m0 / (m0 - m1) if m0 - m1 > 0 else 1.0)
        above = group[group["severity"] > first] if len(fails) else group.iloc[:0]
        rows.append({"variant": variant, "last_inside": last, "first_failure": first,
                     "failure_status": str(fails["status"].iloc[0]) if len(fails) else "",
                     "estimate": estimate, "monotone": bool(above["failed"].all()),
                     "min_margin_at_last_inside": float(below["margin"].iloc[-1]) if len(below) else math.nan})
    return pd.DataFrame(rows)


def failed_metrics(m: dict) -> bool:
    """The failure test of ``points`` on one run's metrics."""
    margin = min(float(m[c]) for c in MARGIN_COLUMNS)
    return m["status"] != "ok" or not margin > 0 or float(m["time_outside_1"]) + float(m["time_outside_2"]) > 0


def run_fails(cfg) -> bool:
    """Simulate one config (as a job would) and apply the failure test."""
    from heli_cli.config.plan import build_plan

    return failed_metrics(build_plan(cfg).experiment.run()[1])


def bisect(cfg, key: str, low: float, high: float, tol: float = BISECTION_TOL, fails=run_fails,
           max_runs: int = BISECTION_MAX_RUNS) -> tuple[float, float, int]:
    """Narrow (low, high] -- low passes, high fails -- to at most ``tol`` wide by bisection on ``key``.

    ``cfg`` is a job's resolved config; each run sets only ``key``. Returns (low, high, runs).
    When the pass/fail boundary is not unique the result is one boundary inside the bracket.
    """
    from omegaconf import OmegaConf

    runs = 0
    while high - low > tol and runs < max_runs:
        mid = 0.5 * (low + high)
        trial = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
        OmegaConf.update(trial, key, mid, merge=False)
        runs += 1
        if fails(trial):
            high = mid
        else:
            low = mid
    return low, high, runs


def bisect_frontiers(table, pts, fr, severity_key: str, tol: float = BISECTION_TOL):
    """``fr`` with columns ``bisect_low``, ``bisect_high`` (the located frontier bracket) and ``bisect_runs``."""
    fr = fr.copy()
    fr["bisect_low"], fr["bisect_high"], fr["bisect_runs"] = math.nan, math.nan, 0
    for i, r in fr.iterrows():
        if not (math.isfinite(r.first_failure) and math.isfinite(r.last_inside)):
            continue
        hit = ((pts["variant"] == r.variant) & (pts["severity"] == r.first_failure)).to_numpy()
        try:
            cfg = load_config_snapshot(Path(str(table[hit]["path"].iloc[0])))
        except OSError:
            continue
        low, high, runs = bisect(cfg, severity_key, r.last_inside, r.first_failure, tol)
        fr.loc[i, ["bisect_low", "bisect_high", "bisect_runs"]] = low, high, runs
    return fr


def pulse_feasibility_bound(plant, reference, base_disturbance, direction, t, low, high) -> tuple[float, float]:
    """(A_max [rad/s^2], time [s] where it is smallest): the largest pulse A * direction on x2'
    for which an input within [low, high] [V] holds the plant on the reference at every t.

    On the reference x1 = x_d, x2 = x_d', eqs. (3)-(4) ask M(x_d) u = x_d'' - N(x_d, x_d') - d(t) - A e,
    so u(A) = u_base - A M^-1 e is linear in A; A_max(t) is where the first channel meets
    its limit. Controller-free: a plant-and-limits bound.
    """
    from heli_cli.model.plant import drift, input_matrix

    t = np.asarray(t, dtype=float)
    xd, xd_dot, xd_ddot = reference.evaluate(t)
    M = input_matrix(plant, xd)
    u_base = np.linalg.solve(M, (xd_ddot - drift(plant, xd, xd_dot) - base_disturbance.evaluate(t))[..., None])[..., 0]
    v = -np.linalg.solve(M, np.broadcast_to(np.asarray(direction, float), xd.shape)[..., None])[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(v > 0, (np.asarray(high) - u_base) / v, np.where(v < 0, (np.asarray(low) - u_base) / v, np.inf))
    per_time = np.min(room, axis=-1)
    k = int(np.argmin(per_time))
    return float(per_time[k]), float(t[k])


def _bound_from_job(job_dir: Path):
    """The feasibility bound of the job's scenario, if it is a sinusoid-plus-pulse disturbance."""
    from heli_cli.config.build import build_experiment
    from heli_cli.scenario.disturbance import Pulse, Sum

    try:
        exp = build_experiment(load_config_snapshot(job_dir))
    except Exception:  # a missing or changed config: the bound is a check, not the result
        return None
    loop = exp.loop
    dist = loop.disturbance
    if not isinstance(dist, Sum) or loop.saturation is None:
        return None
    pulses = [p for p in dist.parts if isinstance(p, Pulse)]
    base = [p for p in dist.parts if not isinstance(p, Pulse)]
    if len(pulses) != 1 or len(base) != 1 or not np.any(pulses[0].amplitude):
        return None
    pulse = pulses[0]
    direction = pulse.amplitude / np.max(np.abs(pulse.amplitude))
    t = np.arange(pulse.t_on, min(pulse.t_off, exp.solver.horizon), 1e-3)
    return pulse_feasibility_bound(loop.plant, loop.reference, base[0], direction, t,
                                   loop.saturation.low, loop.saturation.high) + (direction.tolist(),)


def saturated_before_end(traj, window: float = 0.2) -> float:
    """Fraction of the last ``window`` [s] of a run in which some channel was saturated (u != u0) [-]."""
    late = traj.t >= traj.t[-1] - window
    return float(np.mean(np.any(np.abs(traj["u"][late] - traj["u0"][late]) > 1e-9, axis=1)))


def _bracket(r) -> str:
    """A variant's bisected frontier ``(low, high]``, or "" when it was not bisected."""
    return f"({r.bisect_low:.4g}, {r.bisect_high:.4g}]" if math.isfinite(r.get("bisect_high", math.nan)) else ""


def _barrier_claim(s, w, strong: str, weak: str, bisected: bool, where: str = "") -> list[str]:
    """The weak variant fails at a swept severity at which the strong one was run and stayed inside.

    Both variants run the same grid, so when the weak one's first failure lies below the strong one's, the
    strong one passed at that very severity."""
    ok = math.isfinite(w.first_failure) and (not math.isfinite(s.first_failure) or w.first_failure < s.first_failure)
    how = "leaves the envelope" if w.failure_status == "ok" else f"fails (status {w.failure_status or '--'})"
    evidence = (f"{weak} fails at {w.first_failure:g} (status {w.failure_status or '--'}), {strong} is inside up to "
                f"{s.last_inside:g}" if math.isfinite(w.first_failure) else f"{weak} is inside up to {w.last_inside:g}")
    if bisected and (_bracket(s) or _bracket(w)):
        evidence += f"; bisected: {weak} {_bracket(w) or '--'}, {strong} {_bracket(s) or '--'}"
    reason = ("" if ok else f"{weak} never fails on the swept grid" if not math.isfinite(w.first_failure)
              else f"{strong} fails first" if w.first_failure != s.first_failure
              else (f"both fail first at the same swept severity ({w.first_failure:g}): the grid does not separate "
                    f"them; bisected, {weak} fails in {_bracket(w)} and {strong} in {_bracket(s)}")
              if bisected and _bracket(s) and _bracket(w)
              else "both fail at the same swept severity: the barrier gains nothing here")
    return [f"{weak} {how} at a severity where {strong} stays inside{where}", md_bold("reproduced" if ok else "not reproduced"),
            evidence, reason]


def _saturation_claim(s, strong: str, bisected: bool, bound, saturated_at_failure: float | None,
                      where: str = "") -> list[str]:
    """The strong variant fails too at high severity, with its input saturated; worded from the feasibility bound.

    Reproduced only with both parts measured: a failure on the grid and saturation in the failing run's last
    0.2 s (no trajectory read: the saturation is not checked, so not reproduced)."""
    fails = math.isfinite(s.first_failure)
    saturated = saturated_at_failure is not None and saturated_at_failure > 0
    ok = fails and saturated
    failure = float(s.bisect_high) if bisected and _bracket(s) else float(s.first_failure)
    evidence = (f"{strong} fails in ({s.last_inside:g}, {s.first_failure:g}] with status {s.failure_status}"
                if fails else f"{strong} inside up to {s.last_inside:g}")
    if bisected and _bracket(s):
        evidence += f" (bisected: {_bracket(s)})"
    if saturated_at_failure is not None:
        evidence += (f"; the run at {s.first_failure:g}: input saturated {100 * saturated_at_failure:.0f} % of the "
                     "last 0.2 s before it stopped")
    reading = ""
    if bound is not None:
        evidence += (f"; plant-and-limits bound for holding the reference: {bound[0]:.2f} at t = {bound[1]:.2f} s "
                     f"(pulse direction {bound[2]})")
        if fails and failure < bound[0]:
            evidence += (f": the failure lies below it ({100 * failure / bound[0]:.0f} %), so inputs within the limits "
                         "that hold the reference exist there")
            reading = (", below the plant-and-limits bound: the constraint is not infeasible there, "
                       "the controller loses it under saturation")
        elif fails:
            evidence += f": the failure lies at or above it ({100 * failure / bound[0]:.0f} %)"
            reading = ", at or beyond the plant-and-limits bound: no input within the limits holds the reference there"
    reason = ("" if ok else "the sweep does not reach a severity at which it fails" if not fails
              else "the failing run's input is not saturated in its last 0.2 s" if saturated_at_failure is not None
              else "the failing run's trajectory was not read: its saturation is not checked")
    return [f"at high severity {strong} fails too, with its input saturated{reading}{where}",
            md_bold("reproduced" if ok else "not reproduced"), evidence, reason]


def stress_claims(fr, severity_key: str, bound=None, strong: str = "full", weak: str = "no_blf",
                  saturated_at_failure: float | None = None, groups: dict | None = None) -> str:
    """claims.md of the stress study: the frontier of every variant and the two claims of the study.

    ``groups``: for a sweep with a grouping key, group label (``key=value``) -> the saturated fraction at the
    strong variant's failure in that group (or None); the variants are then ``"<controller>, <label>"`` and the
    two claims are made per group."""
    lines = ["# Envelope stress study: frontier and claims", "",
             f"Severity: `{severity_key}`. A run fails when it leaves the envelope or does not reach the horizon "
             "(a barrier controller stops with barrier_crossed); the frontier is the smallest failing severity.", ""]
    bisected = "bisect_high" in fr.columns
    if bisected:
        lines += [f"Bisection then narrows each bracket of the swept grid to at most {BISECTION_TOL:g} wide "
                      "(the failing job's config with only the severity changed).", ""]
    rows = []
    for _, r in fr.iterrows():
        span = (f"({r.last_inside:g}, {r.first_failure:g}]" if math.isfinite(r.first_failure)
                else f"> {r.last_inside:g} (never failed)")
        note = "" if r.monotone else " (not monotone: passes again above it)"
        located = (f"({r.bisect_low:.4g}, {r.bisect_high:.4g}] after {int(r.bisect_runs)} runs"
                   if bisected and math.isfinite(r.bisect_high) else "--")
        rows.append([r.variant, f"{span}{note}", f"{r.last_inside:g}", f"{r.first_failure:g}", r.failure_status or "--", located])
    lines.append(md_table(["variant", "frontier", "last inside", "first failure", "status there", "bisected frontier"], rows))
    by = {r.variant: r for _, r in fr.iterrows()}
    if bound is not None:
        lines += ["", f"Plant-and-limits bound for holding the reference (no controller): {bound[0]:.2f} at t = {bound[1]:.2f} s "
                  f"(pulse direction {bound[2]})."]
    pairs = ([(f"{strong}, {label}", f"{weak}, {label}", saturated, f" ({label})") for label, saturated in groups.items()]
             if groups is not None else [(strong, weak, saturated_at_failure, "")])
    claims = []
    for strong_name, weak_name, saturated, where in pairs:
        if strong_name in by and weak_name in by:
            s, w = by[strong_name], by[weak_name]
            claims += [_barrier_claim(s, w, strong, weak, bisected, where),
                       _saturation_claim(s, strong, bisected, bound, saturated, where)]
    if claims:
        lines += ["", md_table(CLAIM_COLUMNS, claims)]
    return "\n".join(lines) + "\n"


def _saturation_at_failure(table, pts, fr, strong: str = "full"):
    """saturated_before_end of the strong variant's first failing run, or None."""
    from heli_cli.studies.runs import load_jobs

    row = fr[fr["variant"] == strong]
    if not len(row) or not math.isfinite(row["first_failure"].iloc[0]):
        return None
    hit = ((pts["variant"] == strong) & (pts["severity"] == row["first_failure"].iloc[0])).to_numpy()
    jobs = load_jobs(table[hit].iloc[:1])
    return saturated_before_end(jobs[0].trajectory) if jobs and jobs[0].trajectory is not None else None


def stress(context) -> None:
    """Write ``margin_vs_severity`` (PNG, PDF) into ``<sweep>/figures``, ``frontier.{csv,md}`` and
    ``claims.md`` into ``<sweep>/tables``."""
    import typer

    from heli_cli.plots.paper import margin_figure
    from heli_cli.sinks.figures import save_figure
    from heli_cli.sinks.files import write_text
    from heli_cli.tables import export
    from heli_cli.tables.export import to_markdown

    keys = [k for k in swept_keys(context.study.overrides) if k != VARIANT_KEY]
    if len(keys) not in (1, 2):
        typer.echo(f"stress: needs one swept severity key besides {VARIANT_KEY} (and at most one grouping key "
                   f"before it), got {keys}; no frontier")
        return
    table = context.table
    table = table[table["status"].isin(STATUSES)]
    variant_key, labels = VARIANT_KEY, None
    if len(keys) == 2:  # a frontier per controller and value of the grouping key
        group = keys.pop(0)
        labels = [f"{group}={value}" for value in dict.fromkeys(table[group].astype(str))]
        table = table.assign(variant=table[VARIANT_KEY].astype(str).str.strip("'\"") + f", {group}="
                             + table[group].astype(str))
        variant_key = "variant"
    pts = points(table, keys[0], variant_key)
    fr = bisect_frontiers(table, pts, frontier(pts), keys[0])
    out = context.out_dir
    written = save_figure(margin_figure(pts, keys[0] + " [rad/s^2]" if keys[0].endswith("pulse_magnitude") else keys[0], fr),
                          context.figures_dir / "margin_vs_severity", ("png", "pdf"))
    for fmt in ("md", "csv"):
        export.write(fr, out / f"frontier.{fmt}", fmt, 4)
    bound = next((b for p in table["path"] if (b := _bound_from_job(Path(str(p)))) is not None), None)
    if labels is None:
        text = stress_claims(fr, keys[0], bound, saturated_at_failure=_saturation_at_failure(table, pts, fr))
    else:
        text = stress_claims(fr, keys[0], bound, groups={label: _saturation_at_failure(table, pts, fr, f"full, {label}")
                                                         for label in labels})
    write_text(out / "claims.md", text)
    for path in [*written, out / "frontier.md", out / "frontier.csv", out / "claims.md"]:
        typer.echo(f"wrote {path}")
    typer.echo("\n" + to_markdown(fr, 4))
