"""An identification's folder: ``plant/identified.yaml``, ``identify.json`` and ``identify.png``.

The folder is heli's only when it is new, empty or an earlier identification
(the names below and nothing else, ``identify.json`` carrying ``MARK``, the
figure heli's mark, no symlinks); anything else is refused before a byte is
written, so no file heli did not make is replaced. Every file is written
atomically; ``identify.json`` goes last, so a folder with it is complete.
"""

from __future__ import annotations

import json
import math
import os
import stat
from pathlib import Path

import numpy as np

from heli_cli.errors import KeyedError
from heli_cli.identify.fit import AXES, DEFAULT_FIXED, UNIDENTIFIABLE, Identification, combinations
from heli_cli.model.plant import PlantParams
from heli_cli.sinks.files import write_json, write_text
from heli_cli.sinks.figures import made_by_heli, save_figure
from heli_cli.sinks.safe_read import JSON_BYTES, Unreadable, read_text

PLANT_FILE = Path("plant") / "identified.yaml"
REPORT_FILE = Path("identify.json")
FIGURE_FILE = Path("identify.png")
#: The first line of the plant file and the ``made_by`` of the report.
MARK = "heli identify"
UNITS = {"J_opp": "kg m^2", "J_oyy": "kg m^2", "M_o": "kg", "D_opp": "N m s/rad", "D_oyy": "N m s/rad", "l_o": "m",
         "K_opp": "N m/V", "K_opy": "N m/V", "K_oyp": "N m/V", "K_oyy": "N m/V", "g_o": "m/s^2"}
#: 95 % two-sided normal quantile, for the confidence intervals.
Z95 = 1.959964


def check_out(folder: str | os.PathLike, key: str = "--out") -> Path:
    """``folder`` if heli may write an identification there (new, empty or an earlier one); KeyedError otherwise."""
    folder = Path(folder)
    try:
        info = folder.lstat()
    except FileNotFoundError:
        return folder
    if not stat.S_ISDIR(info.st_mode):
        raise KeyedError(key, f"{folder} exists and is not a folder")
    entries = {p.name for p in folder.iterdir()}
    if not entries:
        return folder
    problem = _not_ours(folder, entries)
    if problem:
        raise KeyedError(key, f"{folder} is not empty and not an earlier heli identify output ({problem}); "
                              "give a new or empty folder")
    return folder


def _not_ours(folder: Path, entries: set[str]) -> str | None:
    strange = entries - {REPORT_FILE.name, FIGURE_FILE.name, PLANT_FILE.parent.name}
    if strange:
        return f"it holds {sorted(strange)[0]}"
    plant_dir = folder / PLANT_FILE.parent
    if plant_dir.is_symlink() or (plant_dir.exists() and not plant_dir.is_dir()):
        return f"{PLANT_FILE.parent} is not a folder"
    if plant_dir.exists() and {p.name for p in plant_dir.iterdir()} - {PLANT_FILE.name}:
        return f"{PLANT_FILE.parent}/ holds other files"
    for name in (REPORT_FILE, PLANT_FILE):
        path = folder / name
        if path.is_symlink():
            return f"{name} is a symlink"
    try:
        report = json.loads(read_text(folder / REPORT_FILE, JSON_BYTES))
    except FileNotFoundError:
        return f"no {REPORT_FILE}"
    except (Unreadable, ValueError):
        return f"{REPORT_FILE} is not heli's"
    if not isinstance(report, dict) or report.get("made_by") != MARK:
        return f"{REPORT_FILE} is not heli's"
    plant_file = folder / PLANT_FILE
    if plant_file.exists():
        try:
            if not read_text(plant_file, JSON_BYTES).startswith(f"# {MARK}"):
                return f"{PLANT_FILE} is not heli's"
        except Unreadable:
            return f"{PLANT_FILE} is not heli's"
    if (folder / FIGURE_FILE).exists() and not made_by_heli(folder / FIGURE_FILE):
        return f"{FIGURE_FILE} is not heli's"
    return None


def plant_yaml(plant: PlantParams, record_name: str) -> str:
    """The ``plant`` option: every key of the schema (``PlantParams``), at full precision."""
    lines = [f"# {MARK}: the plant (1)-(7) fitted to {record_name}; estimates and errors in ../{REPORT_FILE}.",
             "# Use: heli run --config-dir <this folder's parent> plant=identified",
             "defaults:", "  - base_plant", "  - _self_"]
    lines += [f"{name}: {float(getattr(plant, name))!r}    # [{UNITS[name]}]" for name in PlantParams.names()]
    return "\n".join(lines) + "\n"


def report(ident: Identification, record, window_s: float, validation=None) -> dict:
    """The content of ``identify.json``."""
    parameters = {}
    for name in PlantParams.names():
        value = float(getattr(ident.plant, name))
        entry = {"value": value, "unit": UNITS[name], "fixed": name in ident.fixed}
        if name in ident.fixed:
            entry["why_fixed"] = DEFAULT_FIXED.get(name, "fixed by --fix")
        else:
            se = ident.standard_errors[name]
            entry.update(standard_error=se, ci95=[value - Z95 * se, value + Z95 * se],
                         equation_error_start=float(getattr(ident.start, name)),
                         identifiable=name not in ident.not_identifiable)
        parameters[name] = entry
    fits = {"record": _fit(ident.fit), "equation_error_start": _fit(ident.start_fit)}
    if validation is not None:
        fits["validation"] = {"file": validation[0].name, **_fit(validation[1])}
    values = combinations(ident.plant)
    return {
        "made_by": MARK,
        "record": {"file": record.name, "samples": len(record), "sample_time_s": record.dt,
                   "duration_s": float(record.t[-1] - record.t[0]), "rates": "measured" if record.rates is not None
                   else "filtered derivative"},
        "method": {"start": "equation error: linear least squares of (1)-(2) on Savitzky-Golay derivatives",
                   "refine": "output error, multiple shooting: scipy.optimize.least_squares over the free parameters "
                             "and every window's initial state, the plant simulated open loop (RK4) under the "
                             "recorded voltages (zero-order hold)",
                   "window_s": window_s, "windows": int(ident.windows.measured.shape[0]),
                   "evaluations": ident.evaluations, "solver_message": ident.message,
                   "standard_errors": "s^2 (J^T J)^-1 at the solution, residuals taken as independent (a lower bound)",
                   "not_identifiable_when": f"standard error > {UNIDENTIFIABLE:g} x |value|"},
        "fit_percent": fits,
        "fit_definition": "100 (1 - ||y - yhat|| / ||y - mean y||) per axis, yhat the windowed simulation",
        "fixed": {n: float(v) for n, v in ident.fixed.items()},
        "not_identifiable": ident.not_identifiable,
        "parameters": parameters,
        "combinations": {n: {"value": v, "standard_error": ident.combination_errors[n]} for n, v in values.items()},
        "files": {"plant": str(PLANT_FILE), "figure": str(FIGURE_FILE)},
    }


def _fit(fit: dict) -> dict:
    return {axis: (round(float(fit[axis]), 3) if math.isfinite(fit[axis]) else None) for axis in AXES}


def figure(ident: Identification, record_name: str, validation=None):
    """Measured against simulated angles per axis (each window's simulation a segment); a column per record."""
    import matplotlib.pyplot as plt

    from heli_cli.plots.style import RUN_COLOURS, paper_style, width_inches

    columns = [(record_name, ident.windows, ident.simulated, ident.fit)]
    if validation is not None:
        columns.append(validation)
    with paper_style():
        fig, axes = plt.subplots(2, len(columns), figsize=(width_inches("double"), 4.0), squeeze=False,
                                 sharex="col", layout="constrained")
        for c, (name, windows, simulated, fit) in enumerate(columns):
            for i, axis in enumerate(AXES):
                ax = axes[i, c]
                t = np.column_stack([windows.t, np.full(len(windows.t), np.nan)]).ravel()
                measured = np.column_stack([windows.measured[..., i], np.full(len(windows.t), np.nan)]).ravel()
                model = np.column_stack([simulated[..., i], np.full(len(windows.t), np.nan)]).ravel()
                ax.plot(t, measured, color="0.55", lw=0.8, label="measured")
                ax.plot(t, model, color=RUN_COLOURS[0], lw=0.8, ls=(0, (5, 2)), label="simulated")
                ax.set_ylabel(f"{axis} [rad]")
                ax.set_title(f"{name}: {axis}, fit {fit[axis]:.1f} %")
            axes[-1, c].set_xlabel("t [s]")
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside upper center", ncols=2, frameon=False)
    return fig


def write(folder: Path, ident: Identification, record, window_s: float, validation=None) -> dict[str, Path]:
    """Write the figure, the plant and the report (last) into ``folder``; their paths."""
    folder = check_out(folder)
    panel = None
    if validation is not None:
        panel = (validation[0].name, validation[1], validation[2], validation[3])
    paths = {"figure": folder / FIGURE_FILE, "plant": folder / PLANT_FILE, "report": folder / REPORT_FILE}
    save_figure(figure(ident, record.name, panel), paths["figure"].with_suffix(""), formats=("png",))
    write_text(paths["plant"], plant_yaml(ident.plant, record.name))
    write_json(paths["report"], report(ident, record, window_s, None if validation is None
                                       else (validation[0], validation[3])))
    return paths
