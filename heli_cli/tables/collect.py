"""Run and sweep folders -> one tidy DataFrame, one row per job.

A *job folder* is any folder with a ``metrics.json`` or a ``.hydra/overrides.yaml``
(a single run, or one job of a sweep); a *sweep folder* holds ``multirun.yaml``
and its jobs. A job folder without a ``metrics.json`` (killed, timed out, still
running) becomes a row with status ``missing``, one whose ``metrics.json`` cannot be
read or has not the shape heli writes a row with status ``corrupt``; the reason is
in ``error`` (``heli_cli.sinks.run_folder.read_payload``). A job of a sweep that has no
folder at all (deleted, or never started) is a ``missing`` row too, with its job
number, overrides and the path it would have (``heli_cli.tables.expected``). A sweep
whose ``multirun.yaml`` is corrupt (unreadable, or defining more jobs than heli reads)
has a ``corrupt`` row of its own, without a job number, the reason in ``error`` and
the file in ``path``, beside the rows of the job folders found.

Columns, in order: ``sweep`` (the sweep folder, empty for a single run), ``job``
(the sweep's job number), the run's labels ``name``, ``tags`` (comma-joined:
``paper,case2``) and ``notes`` when any job has one (``config/identity.py``), one
column per overridden key (``case``,
``disturbance.scale``, ``controller/nominal``, ...), ``status``, ``error``,
``message``, every metric of ``heli_cli.metrics.core.compute_metrics`` (per-axis
ones end in ``_1`` pitch / ``_2`` yaw), then provenance (``wall_time_s``,
``config_hash``, ``seed_*``, versions, ``git_commit``, ``git_dirty``) and ``path``.

Where one job overrides a key that another does not, the other's cell holds its
effective value: its config-group choice from ``.hydra/hydra.yaml`` or its
config value from ``.hydra/config.yaml``. So ``--where case=1`` also finds a run
that used the default case.
"""

from __future__ import annotations

import math
import os
import re
from array import array
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from heli_cli.config.identity import KEYS as LABEL_KEYS
from heli_cli.config.identity import override_labels, payload_labels
from heli_cli.overrides import split_override
from heli_cli.sinks.run_folder import (CORRUPT, SWEEP_MARKER, is_job, is_sweep, job_number, read_metrics, read_overrides,
                                       snapshot_choices, snapshot_config, usable)

#: Statuses that count as a failed job (diverged / barrier_crossed / solver_failed are results).
FAILED = ("error", "missing", "corrupt", "interrupted")

META_FRONT = ("sweep", "job")
#: Columns holding a comma-joined list (``--where tags=paper`` is membership).
LIST_COLUMNS = ("tags",)
OUTCOME = ("status", "error", "message")
_VERSIONS = ("heli_version", "python", "numpy", "scipy", "hydra")
_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")
_INT = re.compile(r"^[+-]?\d+$")


@dataclass(frozen=True)
class JobFolder:
    path: Path
    sweep: Path | None
    #: The job's overrides from the sweep's multirun.yaml, for a job without a folder of its own.
    expected: tuple[str, ...] | None = None
    #: Why the sweep's multirun.yaml is corrupt, for the row that stands for it (``path`` is that file).
    problem: str | None = None


def find_jobs(paths, expected: bool = True) -> list[JobFolder]:
    """Every job folder in or under ``paths``, sorted by (sweep or run folder, job number).

    ``expected``: also every job a sweep folder found here was launched with but
    that has no job folder (``heli_cli.tables.expected``), as a ``JobFolder`` whose
    ``path`` does not exist, and a ``JobFolder`` with a ``problem`` for a sweep whose
    definition is corrupt. Raises FileNotFoundError for a path that does not exist.
    """
    found: dict[Path, JobFolder] = {}
    sweeps: dict[Path, Path] = {}
    for raw in paths:
        root = Path(raw)
        if not root.exists():
            raise FileNotFoundError(str(raw))
        if root.is_file():
            root = root.parent
        if is_job(root):
            _add(found, root)
            continue
        for here, dirs, _ in os.walk(root):
            folder = Path(here)
            if folder != root and is_job(folder):
                _add(found, folder)
                dirs[:] = []
                continue
            if is_sweep(folder):
                sweeps.setdefault(folder.resolve(), folder)
            dirs[:] = sorted(d for d in dirs if not d.startswith("."))
    if expected:
        _add_expected(found, sweeps)
    return sorted(found.values(), key=_order)


def _add(found: dict, folder: Path) -> None:
    key = folder.resolve()
    if key not in found:
        found[key] = JobFolder(folder, folder.parent if is_sweep(folder.parent) else None)


def _add_expected(found: dict, sweeps: dict[Path, Path]) -> None:
    """A JobFolder for every job of ``sweeps`` whose number no job folder found has (one with the
    reason for a sweep whose definition is corrupt)."""
    from heli_cli.tables.expected import read_definition

    numbers: dict[Path, set] = {}
    for key, job in found.items():
        if job.sweep is not None:
            numbers.setdefault(key.parent, set()).add(job_number(job.path))
    for key, sweep in sweeps.items():
        definition = read_definition(sweep)
        if definition.problem is not None:
            marker = sweep / SWEEP_MARKER
            found.setdefault(marker.resolve(), JobFolder(marker, sweep, (), definition.problem))
        for job in definition.jobs or []:
            if job.num not in numbers.get(key, ()):
                folder = sweep / job.name
                found.setdefault(folder.resolve(), JobFolder(folder, sweep, job.overrides))


def _order(job: JobFolder):
    """By sweep (or run folder), then job number; a sweep's corrupt definition before its jobs."""
    number = -1 if job.problem is not None else job_number(job.path) or 0
    return (str(job.sweep if job.sweep is not None else job.path), number, job.path.name)


def config_text(value) -> str | None:
    """A config value written as an override would write it: ``[0.5,0.8]``, ``true``, ``paper``."""
    if value is None:
        return None
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(config_text(v) or "null" for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(f"{k}:{config_text(v)}" for k, v in value.items()) + "}"
    return str(value)


def effective_value(folder: Path, key: str, cache: dict) -> str | None:
    """The value a job used for ``key`` without overriding it: group choice, else config value."""
    if folder not in cache:
        cache[folder] = (snapshot_choices(folder), snapshot_config(folder))
    choices, config = cache[folder]
    if key in choices:
        return config_text(choices[key])
    node = config
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return config_text(node)


def _typed(values: list, name: str, empty: str = "object") -> pd.Series:
    """Numbers as Int64/float64, everything else as strings (one dtype per column).

    A column with no value at all gets dtype ``empty`` (``float64`` for metrics).
    """
    present = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    if not present and empty == "float64":
        return pd.Series([math.nan] * len(values), name=name, dtype="float64")
    if present and all(isinstance(v, bool) for v in present):
        return pd.Series(values, name=name, dtype="boolean")
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pd.Series(values, name=name, dtype="Int64")
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pd.Series([math.nan if v is None else float(v) for v in values], name=name, dtype="float64")
    if present and all(isinstance(v, str) and _NUMBER.match(v) for v in present):
        if all(_INT.match(v) for v in present):
            return pd.Series([None if v is None else int(v) for v in values], name=name, dtype="Int64")
        return pd.Series([math.nan if v is None else float(v) for v in values], name=name, dtype="float64")
    # let pandas infer: the default string dtype in pandas 3 (what Parquet reads back), object before
    return pd.Series([None if v is None or (isinstance(v, float) and math.isnan(v)) else str(v) for v in values], name=name)


def _display(path: Path | None) -> str | None:
    if path is None:
        return None
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path.resolve())


def read_job(job: JobFolder) -> dict:
    """One job folder as a record: overrides, outcome, metrics, provenance; never raises on bad content."""
    if job.problem is not None:
        return {"sweep": _display(job.sweep), "job": None, "labels": {}, "overrides": {}, "path": _display(job.path),
                "folder": job.sweep, "status": CORRUPT, "error": job.problem, "message": None, "metrics": {},
                "provenance": {}}
    payload = read_metrics(job.path)
    status = payload["status"]
    readable = usable(payload)
    overrides = dict(split_override(o) for o in read_overrides(job.path, payload if readable else None, job.expected))
    record = {
        "sweep": _display(job.sweep), "job": job_number(job.path) if job.sweep is not None else None,
        "labels": _labels(payload if readable else {}, overrides),
        "overrides": {k: v for k, v in overrides.items() if k not in LABEL_KEYS},
        "path": _display(job.path), "folder": job.path,
    }
    if not readable:
        error = payload["error"]
        if job.expected is not None and not job.path.exists():
            error = "no job folder: the job never started, or its folder was deleted"
        record.update(status=status, error=error, message=None, metrics={}, provenance={})
        return record
    metrics = {k: v for k, v in (payload.get("metrics") or {}).items() if k != "status"}
    prov = dict(payload.get("provenance") or {})
    flat = {"wall_time_s": payload.get("wall_time_s"), "config_hash": prov.get("config_hash")}
    flat.update({f"seed_{k}": v for k, v in (prov.get("seeds") or {}).items()})
    flat.update({(k if k.endswith("_version") else f"{k}_version"): prov.get(k) for k in _VERSIONS if k in prov})
    flat["git_commit"] = prov.get("git_commit")
    if "git_dirty" in prov:
        flat["git_dirty"] = prov["git_dirty"]
    record.update(status=status, error=payload.get("error"), message=payload.get("message") or None,
                  metrics=metrics, provenance=flat)
    return record


def _labels(payload: dict, overrides: dict) -> dict:
    """name, tags (one cell), notes from metrics.json, else (a job that never finished) from its overrides."""
    return payload_labels(payload) if any(k in payload for k in LABEL_KEYS) else override_labels(overrides)


#: A key a record does not have (its cell: the job's effective value for an override, else empty).
_ABSENT = object()
_GROUPS = ("overrides", "metrics", "provenance")


class _Column:
    """The cells of one column as they come: 8 bytes a float (an ``array('d')``, the float objects freed)
    while every cell so far is a float, a list of objects from the first other cell on.

    A 2000-job sweep has ~90 000 metric cells: as float objects in lists they would weigh on the table's
    peak memory (an object and a list slot a cell). ``values()`` gives the cells back as objects, in order.
    """

    __slots__ = ("floats", "objects")

    def __init__(self, absent: int = 0):
        self.floats: array | None = array("d")
        self.objects: list | None = None
        for _ in range(absent):
            self.append(_ABSENT)

    def __len__(self) -> int:
        return len(self.floats) if self.objects is None else len(self.objects)

    def append(self, value) -> None:
        if self.objects is None:
            if type(value) is float:
                self.floats.append(value)
                return
            self.objects, self.floats = list(self.floats), None
        self.objects.append(value)

    def values(self) -> list:
        return list(self.floats) if self.objects is None else self.objects


def frame(records, fill: bool = True) -> pd.DataFrame:
    """Records of ``read_job`` (any iterable: a generator is read once, one record at a time) -> the tidy table
    (see the module docstring for its columns).

    The records are taken apart into columns as they come, so a long sweep's table
    holds its cells, not every job's dicts (~6 kB a job, which would make a long
    sweep's peak memory grow with its length). Keys keep their order of first appearance.
    """
    rows = 0
    meta: dict[str, list] = {"sweep": [], "job": [], "path": [], "folder": []}
    labels: dict[str, list] = {key: [] for key in LABEL_KEYS}
    outcome: dict[str, list] = {key: [] for key in OUTCOME}
    groups: dict[str, dict[str, _Column]] = {name: {} for name in _GROUPS}
    texts: dict[str, str] = {}  # one object per distinct text: versions, statuses, override values repeat

    def once(value):
        return texts.setdefault(value, value) if isinstance(value, str) else value

    for r in records:
        for key, column in meta.items():
            column.append(r[key])
        for key, column in labels.items():
            column.append(r.get("labels", {}).get(key))
        for key, column in outcome.items():
            column.append(once(r[key]))
        for name, columns in groups.items():
            for key, value in r[name].items():
                column = columns.get(key)
                if column is None:
                    column = columns[key] = _Column(rows)
                column.append(once(value))
            for column in columns.values():
                if len(column) == rows:  # a key this record has not
                    column.append(_ABSENT)
        rows += 1
    if not rows:
        return pd.DataFrame({k: pd.Series([], dtype=object) for k in (*META_FRONT, *OUTCOME, "path")})
    cache: dict = {}
    columns: dict[str, pd.Series] = {
        "sweep": _typed(meta["sweep"], "sweep"),
        "job": pd.Series(meta["job"], name="job", dtype="Int64"),
    }
    for key, values in labels.items():  # only when some job has one: a table of unlabelled runs stays as it was
        if any(v is not None for v in values):
            columns[key] = pd.Series(values, name=key)  # text always (a name "2" stays "2"): not _typed
    for key, values in groups["overrides"].items():
        columns[key] = _typed([(effective_value(folder, key, cache) if fill else None) if v is _ABSENT else v
                               for v, folder in zip(values.values(), meta["folder"])], key)
    for key, values in outcome.items():
        columns[key] = _typed(values, key)
    for key, values in groups["metrics"].items():
        columns[key] = _typed([None if v is _ABSENT else v for v in values.values()], key, empty="float64")
    for key, values in groups["provenance"].items():
        columns[key] = _typed([None if v is _ABSENT else v for v in values.values()], key)
    columns["path"] = _typed(meta["path"], "path")
    return pd.DataFrame(columns)


def collect(paths, fill: bool = True) -> pd.DataFrame:
    """Every job under ``paths`` as one table (see the module docstring)."""
    return frame((read_job(j) for j in find_jobs(paths)), fill)


def override_columns(table: pd.DataFrame) -> list[str]:
    """The columns that came from overrides (between ``job`` and ``status``, the labels left out)."""
    cols = list(table.columns)
    between = cols[cols.index("job") + 1: cols.index("status")] if "job" in cols and "status" in cols else []
    return [c for c in between if c not in LABEL_KEYS]


def metric_columns(table: pd.DataFrame) -> list[str]:
    """The metric columns (between ``message`` and ``wall_time_s`` / ``path``)."""
    cols = list(table.columns)
    if "message" not in cols:
        return []
    start = cols.index("message") + 1
    end = cols.index("wall_time_s") if "wall_time_s" in cols else cols.index("path")
    return cols[start:end]


def failed(table: pd.DataFrame) -> pd.DataFrame:
    """Rows whose job failed (a status in ``FAILED``)."""
    return table[table["status"].isin(FAILED)]
