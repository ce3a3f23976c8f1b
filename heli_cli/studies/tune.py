"""Study step ``tune``: the Pareto front of a multi-objective gain search, its chosen point, and the rig_gains grid.

The studies ``experiments/tune_gains.yaml`` (the paper's plant, Case 1) and
``experiments/tune_gains_rig.yaml`` (``rig=quanser``, one sample time) search the
adaptive controller's design gains c1 of (26) and c2 of (33) with Hydra's Optuna
sweeper (NSGA-II, seeded) for two objectives, both minimised: the tracking RMSE
``rmse_z1`` [rad] and the control energy ``control_energy`` [V^2 s] (each the mean of
its two axes). The envelope is a constraint: a trial that is not ``ok`` (its barrier
crossed, diverged, failed) returned +inf for both objectives to the sampler, and a
trial outside the envelope for any time is infeasible here too; the front holds the
feasible trials only. (Optuna 2.10's NSGA-II takes a ``constraints_func``, but a
Python callable in a config is code a config names, which heli never instantiates.)

**Chosen point** (the knee): each objective scaled to [0, 1] over the front, the
front point nearest to the ideal corner (0, 0); ties by the earlier trial.

**The grid** of ``experiments/rig_gains_adaptive.yaml`` (its ``controller.c1`` and
``controller.c2`` lines, 3 x 3 pairs) is simulated here with the study's other
settings (those of its first trial) and judged by the same rule; the claims say how
many trials the tuner needed to reach a feasible point at least as good in both
objectives as the grid's choice.

Writes into ``tables/``: ``pareto.{csv,md}`` (the front, the chosen point marked),
``trials.csv`` (every trial: objectives, feasible, on the front), ``grid.{csv,md}``,
``claims.md``; into ``figures/``: ``pareto.{png,pdf}``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

#: The study file whose gain grid the tuner is compared with, and the lines of it that make the grid.
GRID_STUDY = "rig_gains_adaptive"
GRID_KEYS = ("controller.c1", "controller.c2")
#: Units of objectives that ``metrics.labels`` gives none (``metrics/core.py``: the integral of u^2 over time).
_UNITS = {"control_energy": "V^2 s", "total_variation_u": "V"}
#: The number at the start of a sweep job's folder name: the trial's order.
_JOB_NUMBER = re.compile(r"^(\d+)_")


def dominated(values) -> np.ndarray:
    """Per point of ``values`` (n, k), minimised: whether another point is no worse in every objective and
    better in one."""
    v = np.asarray(values, float).reshape(len(values), -1)
    no_worse = (v[None, :, :] <= v[:, None, :]).all(axis=2)
    better = (v[None, :, :] < v[:, None, :]).any(axis=2)
    return (no_worse & better).any(axis=1)


def knee(front) -> int:
    """Index of the chosen point of ``front`` (n, 2), the rule of the module docstring: each objective scaled to
    [0, 1] over the front, the point nearest to (0, 0); the first of equals."""
    f = np.asarray(front, float).reshape(len(front), -1)
    span = f.max(axis=0) - f.min(axis=0)
    scaled = (f - f.min(axis=0)) / np.where(span > 0, span, 1.0)
    return int(np.argmin(np.hypot(*scaled.T)))


def objective(metrics, name: str) -> float:
    """The objective ``name`` of a run's metrics (a mapping): the metric itself, or without an axis suffix the
    mean of its two axes; NaN when missing."""
    if name in metrics:
        values = [metrics[name]]
    else:
        values = [metrics.get(f"{name}_{axis}") for axis in (1, 2)]
    try:
        values = [float(v) for v in values]
    except (TypeError, ValueError):
        return math.nan
    return math.fsum(values) / len(values)


def feasible(status, metrics) -> bool:
    """An ``ok`` run that stayed inside the envelope (no time outside on either axis) with finite metrics."""
    outside = [metrics.get(f"time_outside_{axis}") for axis in (1, 2)]
    try:
        return status == "ok" and all(float(o) == 0.0 for o in outside)
    except (TypeError, ValueError):
        return False


def objective_names(overrides) -> list[str]:
    """The metrics of the study's ``objective=[a,b]`` line (the last one)."""
    from heli_cli.overrides import key_of, value_of

    lines = [o for o in overrides if key_of(o) == "objective"]
    if not lines:
        return []
    return [n.strip() for n in (value_of(lines[-1]) or "").strip("[]").split(",") if n.strip()]


def trial_rows(table, names, search_keys):
    """One row per trial in the order the sampler asked for them: ``trial`` (from 1), the searched gains, the
    two objectives, ``status``, ``feasible``, ``repeats`` (the earlier trial with the same gains, 0 if none: NSGA-II's
    crossover can ask for a point again) and ``front`` (a repeat is not on it again)."""
    import pandas as pd

    rows = []
    for _, row in table.iterrows():
        path = Path(str(row.get("path", "")))
        match = _JOB_NUMBER.match(path.name)
        metrics = {k: row[k] for k in row.index}
        ok = feasible(row.get("status"), metrics)
        values = [objective(metrics, n) for n in names]
        ok = ok and all(math.isfinite(v) for v in values)
        rows.append({"trial": int(match.group(1)) + 1 if match else len(rows) + 1,
                     **{k: row.get(k) for k in search_keys}, **dict(zip(names, values)),
                     "status": str(row.get("status")), "feasible": ok})
    trials = pd.DataFrame(rows).sort_values("trial").reset_index(drop=True)
    first_of = {}
    trials["repeats"] = [first_of.setdefault(tuple(r[k] for k in search_keys), int(r["trial"])) for _, r in
                         trials.iterrows()]
    trials["repeats"] = trials["repeats"].where(trials["repeats"] != trials["trial"], 0)
    trials["front"] = False
    good = trials.index[trials["feasible"] & (trials["repeats"] == 0)]
    if len(good):
        trials.loc[good, "front"] = ~dominated(trials.loc[good, names].to_numpy())
    return trials


def search_box(overrides) -> dict[str, tuple[float, float]]:
    """The searched keys' bounds from the study's ``KEY=interval(low,high)`` lines (also inside ``tag(log,...)``)."""
    from heli_cli.overrides import key_of, value_of

    box = {}
    for line in overrides:
        match = re.search(r"interval\(\s*([^,()]+)\s*,\s*([^,()]+)\s*\)", value_of(line) or "")
        if match:
            box[key_of(line)] = (float(match.group(1)), float(match.group(2)))
    return box


def corner_gains(grid_row, box) -> list[str]:
    """The searched keys at which a grid point (``controller.c1=[a,b]`` values) sits on an end of the box."""
    ends = []
    for key in GRID_KEYS:
        values = [float(v) for v in str(grid_row.get(key, "")).strip("[]").split(",") if v.strip()]
        for i, v in enumerate(values):
            low_high = box.get(f"{key}.{i}")
            if low_high is not None and any(math.isclose(v, end) for end in low_high):
                ends.append(f"{key}.{i}")
    return ends


def grid_overrides(first_job_overrides, search_keys) -> list[str]:
    """The rig_gains grid as a sweep with the study's other settings: the first trial's overrides without its
    searched keys and ``objective``, and the grid study's ``controller.c1`` and ``controller.c2`` lines."""
    from heli_cli.overrides import key_of, quote_case
    from heli_cli.studies.spec import load

    grid = [o for o in load(GRID_STUDY).overrides if key_of(o) in GRID_KEYS]
    dropped = {*search_keys, "objective", *GRID_KEYS}
    base = [o for o in first_job_overrides if key_of(o) not in dropped and not key_of(o).startswith("hydra")]
    base = [o for o in base if not any(key_of(o).startswith(f"{k}.") for k in GRID_KEYS)]
    return quote_case([*base, *grid])


def run_grid(overrides, names):
    """Simulate each job of the sweep ``overrides`` in this process, in Hydra's job order; one row per job: its
    grid gains, objectives, status, feasible. Each job is composed and checked as ``heli run -m`` checks it, and
    simulated as its job would be (no folder is written)."""
    import pandas as pd

    from heli_cli.config.compose import check_overrides
    from heli_cli.overrides import key_of, value_of

    checked = []
    check_overrides(["-m", *overrides], on_job=checked.append)
    rows = []
    for job in checked:
        traj, metrics = job.experiment.run()
        values = [objective(metrics, n) if traj.status == "ok" else math.inf for n in names]
        ok = feasible(traj.status, metrics) and all(math.isfinite(v) for v in values)
        gains = {key_of(o): value_of(o) for o in job.overrides if key_of(o) in GRID_KEYS}
        rows.append({**gains, **dict(zip(names, values)), "status": traj.status, "feasible": ok})
    return pd.DataFrame(rows)


def search_settings(job_dir: Path) -> str:
    """The sampler and its budget, from a trial's ``.hydra/hydra.yaml`` (what the sweeper ran with)."""
    from heli_cli.sinks.run_folder import HYDRA_SNAPSHOT, load_yaml

    node = load_yaml(Path(job_dir) / HYDRA_SNAPSHOT)
    sweeper = ((node or {}).get("hydra") or {}).get("sweeper") if isinstance(node, dict) else None
    if not isinstance(sweeper, dict):
        return "sampler unknown"
    sampler = sweeper.get("sampler") if isinstance(sweeper.get("sampler"), dict) else {}
    fields = ", ".join(f"{k} {sampler[k]}" for k in ("seed", "population_size") if sampler.get(k) is not None)
    name = str(sampler.get("_target_", "")).rsplit(".", 1)[-1] or "sampler"
    return f"{name} ({fields}), {sweeper.get('n_trials')} trials in batches of {sweeper.get('n_jobs')}"


def evaluations_to_reach(trials, names, point) -> int | None:
    """The number of trials the tuner ran until one was feasible and no worse than ``point`` in every objective;
    None if none was."""
    for _, row in trials.iterrows():
        if row["feasible"] and all(row[n] <= p for n, p in zip(names, point)):
            return int(row["trial"])
    return None


def _base(name: str) -> str:
    """A metric's name without its axis suffix."""
    return name[:-2] if name[-2:] in ("_1", "_2") else name


def _gains(row, keys) -> str:
    return ", ".join(f"{k.removeprefix('controller.')}={_num(row[k])}" for k in keys)


def _num(value) -> str:
    try:
        return f"{float(value):.4g}"
    except (TypeError, ValueError):
        return str(value)


def claims_text(trials, chosen, grid, grid_pick, reached, names, units, settings, corner=()) -> str:
    """``claims.md``: the search's settings, the chosen point and rule, the front, the grid comparison."""
    from heli_cli.sinks.markup import md_table

    search_keys = [c for c in trials.columns if c.startswith("controller.")]
    n, n_ok, n_front = len(trials), int(trials["feasible"].sum()), int(trials["front"].sum())
    lines = ["# Tuning study: Pareto front of the adaptive controller's gains", "",
             f"Settings: {settings}", "",
             f"{n} trials, {n_ok} feasible (status ok, inside the envelope), {n_front} on the front. A trial that is "
             "not ok returned +inf for both objectives to the sampler; infeasible trials are not on the front. "
             f"{int((trials['repeats'] > 0).sum())} trial(s) repeat an earlier trial's gains (counted once).", "",
             f"Objectives (minimised): {', '.join(f'{a} [{u}]' for a, u in zip(names, units))}, each the mean of the "
             "two axes.", ""]
    if chosen is None:
        lines += ["**No feasible trial**: no point is chosen.", ""]
    else:
        lines += ["Chosen point (the knee: each objective scaled to [0, 1] over the front, the front point nearest to "
                  f"the ideal corner): trial {int(chosen['trial'])}, {_gains(chosen, search_keys)}; "
                  + ", ".join(f"{a} = {_num(chosen[a])} {u}" for a, u in zip(names, units)) + ".", ""]
    if grid is not None:
        g_ok = int(grid["feasible"].sum())
        lines += [f"## Against the grid of `{GRID_STUDY}` ({len(grid)} evaluations, {g_ok} feasible)", ""]
        if grid_pick is None:
            lines += ["No grid point is feasible.", ""]
        else:
            gkeys = [k for k in GRID_KEYS if k in grid.columns]
            lines += ["The grid's choice by the same rule: "
                      + ", ".join(f"{k.removeprefix('controller.')}={grid_pick[k]}" for k in gkeys) + "; "
                      + ", ".join(f"{a} = {_num(grid_pick[a])} {u}" for a, u in zip(names, units)) + ".", ""]
            if reached is None:
                lines.append(f"**Not reached**: none of the tuner's {n} trials is feasible and no worse than the "
                             "grid's choice in both objectives.")
                if corner and len(corner) == len(search_keys):
                    lines.append("The grid's choice has every searched gain at an end of the search box (a corner, "
                                 "which the grid evaluates by construction and a sampler drawing inside the box "
                                 "almost never reaches).")
            else:
                lines.append(f"The tuner reached a feasible point no worse than the grid's choice in both objectives "
                             f"at trial {reached} of {n} (the grid needed all {len(grid)} evaluations to find its "
                             "choice).")
            if chosen is not None:
                better = all(chosen[a] <= grid_pick[a] for a in names)
                lines.append(f"The tuner's chosen point {'dominates or equals' if better else 'does not dominate'} "
                             "the grid's choice.")
            covered = int(sum(any(r["front"] and all(r[a] <= g[a] for a in names) for _, r in trials.iterrows())
                              for _, g in grid[grid["feasible"]].iterrows()))
            lines += ["", f"Feasible grid points matched or beaten in both objectives by a front point: {covered} of "
                      f"{g_ok}.", ""]
    front = trials[trials["front"]].sort_values(names[0])
    lines += ["## The front", "",
              md_table(["trial", *(k.removeprefix("controller.") for k in search_keys), *names, "chosen"],
                       [[int(r["trial"]), *(_num(r[k]) for k in search_keys), *(_num(r[a]) for a in names),
                         "yes" if chosen is not None and r["trial"] == chosen["trial"] else ""]
                        for _, r in front.iterrows()]), ""]
    return "\n".join(lines)


def tune(context) -> None:
    """Write the front, the trials, the grid comparison, the claims and the figure of a tuning study's sweep."""
    import typer

    from heli_cli.metrics.labels import unit
    from heli_cli.plots.tune import pareto_front_figure
    from heli_cli.sinks.figures import save_figure
    from heli_cli.sinks.files import write_text
    from heli_cli.sinks.run_folder import read_metrics
    from heli_cli.tables import export

    names = objective_names(context.study.overrides)
    table = context.table
    if len(names) != 2:
        typer.echo(f"tune: the study must set objective=[a,b] (two metrics), got {names}; nothing to write")
        return
    if not len(table) or "path" not in table.columns:
        typer.echo("tune: no trials; nothing to write")
        return
    search_keys = sorted({c for c in table.columns if re.fullmatch(r"controller\.c[12]\.\d", str(c))})
    trials = trial_rows(table, names, search_keys)
    out = context.out_dir
    front = trials[trials["front"]]
    chosen = front.iloc[knee(front[names].to_numpy())] if len(front) else None
    chosen_trial = int(chosen["trial"]) if chosen is not None else -1
    trials["chosen"] = trials["trial"] == chosen_trial
    first = read_metrics(Path(str(table.sort_values("path")["path"].iloc[0])))  # trial 1: folder 0_...
    grid = grid_pick = reached = None
    if first.get("overrides"):
        grid = run_grid(grid_overrides(first["overrides"], search_keys), names)
        gfront = grid[grid["feasible"]]
        if len(gfront):
            gfront = gfront[~dominated(gfront[names].to_numpy())]
            grid_pick = gfront.iloc[knee(gfront[names].to_numpy())]
            reached = evaluations_to_reach(trials, names, [grid_pick[n] for n in names])
    written = []
    pareto = front.sort_values(names[0]).assign(chosen=lambda f: f["trial"] == chosen_trial)
    for fmt in ("csv", "md"):
        written.append(export.write(pareto.drop(columns=["front", "feasible", "repeats"]), out / f"pareto.{fmt}", fmt, 4))
    written.append(export.write(trials, out / "trials.csv", "csv", 4))
    if grid is not None:
        for fmt in ("csv", "md"):
            written.append(export.write(grid, out / f"grid.{fmt}", fmt, 4))
    units = [unit(_base(n)) or _UNITS.get(_base(n), "-") for n in names]
    first_dir = Path(str(table.sort_values("path")["path"].iloc[0]))
    settings = (f"`{' '.join(o for o in first.get('overrides', []) if o.split('=', 1)[0] not in search_keys)}`; "
                f"{search_settings(first_dir)}")
    corner = corner_gains(grid_pick, search_box(context.study.overrides)) if grid_pick is not None else []
    write_text(out / "claims.md", claims_text(trials, chosen, grid, grid_pick, reached, names, units, settings, corner))
    written.append(out / "claims.md")
    feasible_pts = trials.loc[trials["feasible"], names].to_numpy()
    fig = pareto_front_figure(feasible_pts, front[names].to_numpy(),
                              None if chosen is None else chosen[names].to_numpy(float),
                              None if grid is None else grid.loc[grid["feasible"], names].to_numpy(float),
                              None if grid_pick is None else grid_pick[names].to_numpy(float),
                              labels=[f"{n} [{u}]" for n, u in zip(names, units)])
    written += save_figure(fig, context.figures_dir / "pareto", ("png", "pdf"))
    for path in written:
        typer.echo(f"wrote {path}")
