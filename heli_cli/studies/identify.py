"""Study step ``identify``: the twin's loop -- record the rig, identify it, design on the identified plant, run on the rig.

The study (``experiments/identify.yaml``) runs the adaptive controller on the rig
(``rig=quanser``) twice: designed on Table 1 (``controller/nominal=paper``, the
controller's model is the paper's plant) and on the rig's exact model
(``controller/nominal=same``, Delta N = 0: the best a model can do). This step
then does what a lab would do between the two:

1. **Record** the rig: ``identify/experiment.py``'s closed-loop experiment (a PD on
   the rig's model plus multisine voltages, sampled at ``RECORD_SAMPLE_TIME`` with
   the input held, the rig's amplifier limits, encoders of whole counts plus noise)
   on the rig's plant, ``RECORD_S`` long, once to fit (seed ``SEEDS[0]``) and once
   to validate (seed ``SEEDS[1]``).
2. **Identify** it as ``heli identify`` does (equation error, then output error by
   multiple shooting), with the parameters a record cannot scale (mass,
   centre-of-mass distance, g, yaw inertia: ``identify.fit.DEFAULT_FIXED``) held at
   the rig's values, as a lab holds them from a scale and a drawing; the free ones
   start from Table 1.
3. **Design** on the identified plant: the exact-model job's config with every
   ``controller.nominal.*`` key set to the identified value, run on the same rig.

Writes into ``<sweep>/identify/`` the identification as ``heli identify`` writes it
(``plant/identified.yaml``, ``identify.json``, ``identify.png``); into ``tables/``:
``designs.{csv,md}`` (the three designs on the rig), ``parameters.{csv,md}`` (the
rig's, Table 1's and the identified values with their errors) and ``claims.md``.
"""

from __future__ import annotations

import math
from pathlib import Path

from heli_cli.model.quanser import ENCODER_COUNTS
from heli_cli.sinks.markup import md_bold, md_table
from heli_cli.studies.claims import CLAIM_COLUMNS
from heli_cli.studies.runs import choice

#: The identification record [s], its sample time [s] and the seeds of the fitted and the validation record.
RECORD_S = 20.0
RECORD_SAMPLE_TIME = 0.01
SEEDS = (0, 1)
#: The record's encoders: the rig's counts per revolution and the noise std [rad] of ``sensors=encoder_noise``.
RECORD_COUNTS = ENCODER_COUNTS
RECORD_NOISE_RAD = (0.0015, 0.0008)
#: Thresholds of the claims: a combination recovered within this relative error [-]; a validation fit of at
#: least this [%] on both axes; an identified design "as good as the exact model" within this relative RMSE [-].
COMBINATION_TOL = 0.05
VALIDATION_FIT = 90.0
RMSE_TOL = 0.10
#: The designs in the order of the table: label, how the controller's model is set.
DESIGNS = (("Table 1", "controller/nominal=paper"), ("identified", "controller.nominal.* = the identified plant"),
           ("exact", "controller/nominal=same"))
MARGIN_COLUMNS = ("min_margin_lower_1", "min_margin_lower_2", "min_margin_upper_1", "min_margin_upper_2")


def rig_of(cfg):
    """(plant, amplifier limits (pitch, yaw) [V]) of a job's config."""
    from heli_cli.config.build import build_experiment

    loop = build_experiment(cfg).loop
    limits = (24.0, 24.0) if loop.saturation is None else tuple(float(v) for v in loop.saturation.high)
    return loop.plant, limits


def record_rig(plant, limits):
    """The fitted and the validation record of the identification experiment on ``plant`` (``Record`` each)."""
    from heli_cli.identify.experiment import closed_loop_records
    from heli_cli.identify.record import check_record

    frames = closed_loop_records(plant, SEEDS, duration=RECORD_S, sample_time=RECORD_SAMPLE_TIME, limits_v=limits,
                                 counts=RECORD_COUNTS, noise_rad=RECORD_NOISE_RAD)
    return [check_record(frame, f"rig record (seed {seed})") for frame, seed in zip(frames, SEEDS)]


def identify_rig(plant, record, validation, progress=None):
    """``heli identify``'s fit of ``record`` with the scale held at ``plant``'s values; (identification, validation)
    where validation is (record, windows, simulated, fit per axis [%])."""
    from heli_cli.identify.fit import output_error, predict
    from heli_cli.identify.settings import fixed_parameters

    ident = output_error(record, fixed_parameters([], [], base=plant), progress=progress)
    windows, simulated, fit = predict(ident.plant, validation)
    return ident, (validation, windows, simulated, fit)


def with_nominal(cfg, plant):
    """A copy of the job's config whose controller's model is ``plant`` (every ``controller.nominal.*`` key)."""
    from omegaconf import OmegaConf

    from heli_cli.model.plant import PlantParams

    copy = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    for name in PlantParams.names():
        OmegaConf.update(copy, f"controller.nominal.{name}", float(getattr(plant, name)), merge=False)
    return copy


def run_metrics(cfg) -> dict:
    """One run of the config (as a job runs it): its metrics."""
    from heli_cli.config.plan import build_plan

    return build_plan(cfg).experiment.run()[1]


def design_row(label: str, how: str, m) -> dict:
    """One row of ``designs``: the run's status, tracking, envelope margin and input (``m``: metrics, a mapping)."""
    def number(key):
        try:
            return float(m[key])
        except (KeyError, TypeError, ValueError):
            return math.nan

    return {"design": label, "controller model": how, "status": str(m.get("status", "")), "t_end": number("t_end"),
            "rmse_z1_1": number("rmse_z1_1"), "rmse_z1_2": number("rmse_z1_2"),
            "min_margin": min(number(c) for c in MARGIN_COLUMNS),
            "time_outside": number("time_outside_1") + number("time_outside_2"),
            "max_abs_u_1": number("max_abs_u_1"), "max_abs_u_2": number("max_abs_u_2")}


def parameter_rows(rig, ident) -> list[dict]:
    """Per parameter and per identifiable combination: the rig's value, Table 1's, the identified one and its error."""
    from heli_cli.identify.fit import combinations
    from heli_cli.model.plant import PlantParams

    paper = PlantParams()
    rows = []
    for name in PlantParams.names():
        true, found = float(getattr(rig, name)), float(getattr(ident.plant, name))
        rows.append({"quantity": name, "rig": true, "Table 1": float(getattr(paper, name)), "identified": found,
                     "error_percent": 100 * (found - true) / true if true else math.nan,
                     "standard_error": ident.standard_errors.get(name, math.nan),
                     "held": "held at the rig's value" if name in ident.fixed else ""})
    truth, table1, found = combinations(rig), combinations(paper), combinations(ident.plant)
    for name, true in truth.items():
        rows.append({"quantity": name, "rig": true, "Table 1": table1[name], "identified": found[name],
                     "error_percent": 100 * (found[name] - true) / true if true else math.nan,
                     "standard_error": ident.combination_errors[name], "held": ""})
    return rows


def _inside(row: dict) -> bool:
    return row["status"] == "ok" and row["min_margin"] > 0 and not row["time_outside"] > 0


def _rmse(row: dict) -> str:
    return f"RMSE {row['rmse_z1_1']:.4f} / {row['rmse_z1_2']:.4f} rad"


def _run(row: dict) -> str:
    return (f"{row['design']}: status {row['status']}, t_end {row['t_end']:g} s, {_rmse(row)}, "
            f"min margin {row['min_margin']:.4f} rad")


def identify_claims(designs: dict, parameters: list[dict], fits: dict, header: str) -> str:
    """claims.md: what the identification recovered and predicted, and what the identified design does on the rig."""
    claims = []
    combos = [r for r in parameters if "/" in r["quantity"]]
    worst = max(combos, key=lambda r: abs(r["error_percent"]))
    ok = all(abs(r["error_percent"]) <= 100 * COMBINATION_TOL for r in combos)
    claims.append(["The record recovers the rig's identifiable combinations (torques per unit inertia at theta = 0); "
                   f"read as: each within {100 * COMBINATION_TOL:g} %.", md_bold("reproduced" if ok else "not reproduced"),
                   f"largest error {worst['error_percent']:+.2f} % ({worst['quantity']}); "
                   + ", ".join(f"{r['quantity']} {r['error_percent']:+.2f} %" for r in combos),
                   "" if ok else f"{worst['quantity']} is off by {worst['error_percent']:+.2f} %"])
    val = fits["validation"]
    ok = all(math.isfinite(val[a]) and val[a] >= VALIDATION_FIT for a in ("pitch", "yaw"))
    claims.append(["The identified plant predicts a record it was not fitted to (another excitation and noise); "
                   f"read as: fit >= {VALIDATION_FIT:g} % on both axes.", md_bold("reproduced" if ok else "not reproduced"),
                   f"fit on the fitted record pitch {fits['record']['pitch']:.1f} %, yaw {fits['record']['yaw']:.1f} %; "
                   f"on the validation record pitch {val['pitch']:.1f} %, yaw {val['yaw']:.1f} %",
                   "" if ok else "the validation fit is below the threshold on an axis"])
    table1, found, exact = designs["Table 1"], designs["identified"], designs["exact"]
    close = all(math.isfinite(found[k]) and found[k] <= (1 + RMSE_TOL) * exact[k] for k in ("rmse_z1_1", "rmse_z1_2"))
    ok = _inside(found) and _inside(exact) and close
    claims.append(["Designed on the identified plant, the controller keeps the envelope on the rig and tracks as "
                   f"designed on the rig's exact model; read as: inside, RMSE within {100 * RMSE_TOL:g} % per axis.",
                   md_bold("reproduced" if ok else "not reproduced"), f"{_run(found)}; {_run(exact)}",
                   "" if ok else "the identified design leaves the envelope or stops" if not _inside(found)
                   else "the exact design itself does not keep the envelope" if not _inside(exact)
                   else "its RMSE is more than the tolerance above the exact design's"])
    worse = (not _inside(table1)) or all(table1[k] > found[k] for k in ("rmse_z1_1", "rmse_z1_2"))
    claims.append(["Designed on Table 1 instead, the same controller does worse on the rig; read as: it leaves the "
                   "envelope or stops, or tracks worse on both axes than the identified design.",
                   md_bold("reproduced" if worse and _inside(found) else "not reproduced"), f"{_run(table1)}; {_run(found)}",
                   "" if worse and _inside(found) else "the identified design does not keep the envelope" if worse
                   else "Table 1's design keeps the envelope and tracks no worse on some axis"])
    return header + "\n\n" + md_table(CLAIM_COLUMNS, claims) + "\n"


def _job(table, nominal: str):
    """The study's job whose ``controller/nominal`` choice is ``nominal``, or None."""
    rows = [row for _, row in table.iterrows() if choice(row, "controller/nominal") == nominal]
    return rows[0] if rows else None


def identify(context) -> None:
    """Record, identify, design and run (the module docstring); write the identification, the tables and claims."""
    import pandas as pd
    import typer

    from heli_cli.errors import KeyedError
    from heli_cli.identify.fit import MAX_EVALUATIONS, WINDOW_S
    from heli_cli.identify.report import write as write_identification
    from heli_cli.sim.trajectory import STATUSES
    from heli_cli.sinks.files import write_text
    from heli_cli.sinks.run_folder import load_config_snapshot
    from heli_cli.sinks.terminal import count_bar
    from heli_cli.tables import export

    table1_job, exact_job = _job(context.table, "paper"), _job(context.table, "same")
    if table1_job is None or exact_job is None:
        typer.echo("identify: needs a job with controller/nominal=paper and one with controller/nominal=same; "
                   "nothing identified")
        return
    for job in (table1_job, exact_job):
        if str(job["status"]) not in STATUSES:  # no simulation result: nothing to compare with
            typer.echo(f"identify: {job['path']} has no result (status {job['status']}); nothing identified")
            return
    cfg = load_config_snapshot(Path(str(exact_job["path"])))
    rig, limits = rig_of(cfg)
    record, validation = record_rig(rig, limits)
    with count_bar(MAX_EVALUATIONS, "identify: output error") as advance:
        ident, checked = identify_rig(rig, record, validation, advance)
    paths = write_identification(Path(context.sweep_dir) / "identify", ident, record, WINDOW_S, checked)
    try:
        identified = run_metrics(with_nominal(cfg, ident.plant))
    except KeyedError as exc:  # an identified model the controller cannot use (a singular input matrix)
        typer.echo(f"identify: the identified plant cannot be the controller's model: {exc}")
        identified = {"status": "error"}
    runs = {"Table 1": table1_job, "identified": identified, "exact": exact_job}  # the jobs' rows hold their metrics
    designs = {label: design_row(label, how, runs[label]) for label, how in DESIGNS}
    parameters = parameter_rows(rig, ident)
    out = context.out_dir
    written = []
    for name, rows, precision in (("designs", list(designs.values()), 4), ("parameters", parameters, 6)):
        for fmt in ("csv", "md"):
            written.append(export.write(pd.DataFrame(rows), out / f"{name}.{fmt}", fmt, precision))
    fits = {"record": ident.fit, "validation": checked[3]}
    header = "\n".join([
        "# The twin's loop on the rig: record, identify, design, run", "",
        f"Rig: the study's `rig=quanser` jobs ({float(cfg.sim.T):g} s, controller `{choice(exact_job, 'controller') or 'full'}`). "
        f"Records: `heli_cli/identify/experiment.py` on the rig's plant, {RECORD_S:g} s at {RECORD_SAMPLE_TIME:g} s, "
        f"amplifier limits {limits[0]:g} / {limits[1]:g} V, encoders of {RECORD_COUNTS[0]} / {RECORD_COUNTS[1]} counts "
        f"per revolution with noise {1e3 * RECORD_NOISE_RAD[0]:g} / {1e3 * RECORD_NOISE_RAD[1]:g} mrad, "
        f"seeds {SEEDS[0]} (fitted) and {SEEDS[1]} (validation). "
        "Identified as `heli identify` does, the mass, centre-of-mass distance, g and yaw inertia held at the rig's "
        "values, the free parameters started from Table 1; the identification is in `identify/`."])
    write_text(out / "claims.md", identify_claims(designs, parameters, fits, header))
    for path in [*paths.values(), *written, out / "claims.md"]:
        typer.echo(f"wrote {path}")
    typer.echo("\n" + export.to_markdown(pd.DataFrame(list(designs.values())), 4))
