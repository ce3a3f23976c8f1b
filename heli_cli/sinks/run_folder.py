"""The run-folder format: every file name in a run or sweep folder, and their readers and writers.

A *job folder* (a single run, or one job of a sweep) holds:

- ``metrics.json`` (``METRICS``): the job's record, written last, so its presence
  marks a finished job; ``write_metrics`` writes it, ``read_payload`` reads it
  back for every reader (tables, listings, plots, view, verify, resume) and never
  raises on bad content: a damaged file is a payload with status ``corrupt`` and
  the reason, an absent one status ``missing``;
- ``timeseries.parquet`` (``TIMESERIES``): the trajectory, the record of truth
  (``write_timeseries`` / ``read_timeseries``);
- ``recording.rrd`` (``RECORDING``): the Rerun view of the run;
- a Monte Carlo study instead: ``mc_metrics.parquet`` (one row per scenario),
  ``mc_summary.json`` and ``mc_worst_timeseries.parquet``;
- ``.hydra/`` (``SNAPSHOT``), Hydra's snapshot of the job: ``config.yaml`` (the
  resolved config), ``overrides.yaml`` (the job's overrides) and ``hydra.yaml``
  (the group choices in ``hydra.runtime.choices``).

A *sweep folder* holds ``multirun.yaml`` (``SWEEP_MARKER``, written by Hydra
before any job starts), a job folder per job (``<num>_<slug>``) and the sweep
table ``metrics.parquet`` / ``metrics.csv`` (``TABLE_NAMES``). A view may add
``comparison.rrd`` (``COMPARISON``) beside the runs it overlays.

The writes go through ``heli_cli.sinks.files`` (temporary file, then rename), the
reads through ``heli_cli.sinks.safe_read`` (a regular file only, of bounded size; YAML
of bounded nodes, aliases expanded): a folder is data anyone may have put there.
"""

from __future__ import annotations

import errno
import io
import json
import math
import os
import re
from pathlib import Path

from heli_cli.sinks.files import write_json, write_parquet
from heli_cli.sinks.safe_read import JSON_BYTES, Unreadable, open_binary, read_bytes, read_yaml_text
from heli_cli.sinks.safe_read import load_yaml as read_yaml  # bounded, FileNotFoundError or Unreadable

METRICS = "metrics.json"
#: A running job's live status (``heli_cli.sinks.live_status``): present only while it runs, or after it was killed.
STATUS = "status.json"
TIMESERIES = "timeseries.parquet"
RECORDING = "recording.rrd"
COMPARISON = "comparison.rrd"
MC_METRICS = "mc_metrics.parquet"
MC_SUMMARY = "mc_summary.json"
MC_WORST_TIMESERIES = "mc_worst_timeseries.parquet"
SNAPSHOT = ".hydra"
CONFIG_SNAPSHOT = f"{SNAPSHOT}/config.yaml"
OVERRIDES_SNAPSHOT = f"{SNAPSHOT}/overrides.yaml"
HYDRA_SNAPSHOT = f"{SNAPSHOT}/hydra.yaml"
SWEEP_MARKER = "multirun.yaml"
TABLE_NAMES = ("metrics.parquet", "metrics.csv")
#: What Hydra's Optuna sweeper writes into a search's sweep folder at its end: ``best_params`` and ``best_value``.
SEARCH_RESULT = "optimization_results.yaml"
#: Files ``heli verify`` compares bit for bit when either folder has them (besides metrics.json).
ARTEFACTS = (TIMESERIES, MC_METRICS, MC_WORST_TIMESERIES, MC_SUMMARY)
#: Hydra's job log, written only under ``hydra/job_logging=default`` (``hydra.job.name`` is ``heli``).
JOB_LOG = "heli.log"
#: The files of the ``.hydra/`` snapshot folder.
SNAPSHOT_FILES = ("config.yaml", "hydra.yaml", "overrides.yaml")
#: A job's time series (a single run's; a Monte Carlo study's worst scenario) and a study's own results.
TIMESERIES_FILES = (TIMESERIES, MC_WORST_TIMESERIES)
STUDY_FILES = (MC_METRICS, MC_SUMMARY)
#: Figures ``heli plot`` writes into a run folder, by suffix; the folders of a sweep a study writes into.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
FIGURE_DIR, TABLE_DIR = "figures", "tables"
STUDY_DIRS = (TABLE_DIR, FIGURE_DIR)
#: Every file heli (or Hydra for it) writes directly in a job folder: ``heli clean`` removes no other.
JOB_FILES = (METRICS, STATUS, RECORDING, *TIMESERIES_FILES, *STUDY_FILES, JOB_LOG)

#: Statuses ``read_payload`` gives a job folder whose metrics.json it cannot use.
MISSING, CORRUPT = "missing", "corrupt"
_STATUS = re.compile(r"^[a-z][a-z_]*$")
_JOB_NUM = re.compile(r"^(\d+)_")


# --- the folder kinds -------------------------------------------------------------------------------

def is_job(folder: Path) -> bool:
    """A job folder: it has a ``metrics.json`` or Hydra's ``.hydra/overrides.yaml``."""
    folder = Path(folder)
    return (folder / METRICS).is_file() or (folder / OVERRIDES_SNAPSHOT).is_file()


def is_sweep(folder: Path) -> bool:
    """A sweep folder: it has Hydra's ``multirun.yaml``."""
    return (Path(folder) / SWEEP_MARKER).is_file()


def job_number(folder: Path) -> int | None:
    """The job number of a sweep's job folder (``3_case=1`` -> 3), None for another name."""
    m = _JOB_NUM.match(Path(folder).name)
    return int(m.group(1)) if m else None


# --- metrics.json -----------------------------------------------------------------------------------

def write_metrics(run_dir: Path, payload: dict) -> None:
    """The job's ``metrics.json`` (NaN/inf written as null)."""
    write_json(Path(run_dir) / METRICS, payload)


def _kind(value) -> str:
    return {dict: "an object", list: "a list", str: "text", bool: "a boolean", type(None): "null"}.get(
        type(value), "a number" if isinstance(value, (int, float)) else type(value).__name__)


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def payload_problem(data) -> str | None:
    """Why ``data`` (a parsed metrics.json) is not a job payload heli can use, or None.

    The shape heli writes: an object with ``status`` (a lowercase word), ``error``
    and ``message`` (text or null), ``overrides`` (a list of text), ``metrics``
    (an object of numbers, booleans, text or null), ``provenance`` (an object,
    ``seeds`` in it an object) and ``wall_time_s`` (a number or null); every key
    but ``status`` may be absent, and other keys (``traceback``, ``warnings``,
    ``mc``, more provenance) are not checked.
    """
    if not isinstance(data, dict):
        return f"not a JSON object (got {_kind(data)})"
    status = data.get("status")
    if not isinstance(status, str) or not _STATUS.match(status):
        return f"status is {_kind(status) if not isinstance(status, str) else repr(status)}, not a status word such as ok or error"
    for key in ("error", "message"):
        if data.get(key) is not None and not isinstance(data[key], str):
            return f"{key} is {_kind(data[key])}, not text"
    overrides = data.get("overrides")
    if overrides is not None and not (isinstance(overrides, list) and all(isinstance(o, str) for o in overrides)):
        return "overrides is not a list of text"
    metrics = data.get("metrics")
    if metrics is not None:
        if not isinstance(metrics, dict):
            return f"metrics is {_kind(metrics)}, not an object"
        for name, value in metrics.items():
            if value is not None and not isinstance(value, (str, bool, int, float)):
                return f"metrics.{name} is {_kind(value)}, not a number"
    prov = data.get("provenance")
    if prov is not None:
        if not isinstance(prov, dict):
            return f"provenance is {_kind(prov)}, not an object"
        if prov.get("seeds") is not None and not isinstance(prov["seeds"], dict):
            return f"provenance.seeds is {_kind(prov['seeds'])}, not an object"
    wall = data.get("wall_time_s")
    if wall is not None and not _number(wall):
        return f"wall_time_s is {_kind(wall)}, not a number"
    return None


def read_payload(path: str | os.PathLike, nan_nulls: bool = True) -> dict:
    """A job's ``metrics.json`` (the file at ``path``) as a checked payload; never raises on what the file holds.

    Returns the payload (null metrics as NaN, unless ``nan_nulls`` is false) if it has
    the shape heli writes (``payload_problem``) and numbers heli can hold (``_bounds_problem``);
    else ``{"status": "corrupt", "error": "metrics.json: <why>"}``; if there is no such
    file, ``{"status": "missing", "error": ...}``. Only a regular file of at most
    ``safe_read.JSON_BYTES`` is read (``heli_cli.sinks.safe_read``: a FIFO named
    metrics.json would block a reader forever).
    """
    path = Path(path)
    name = path.name
    try:
        raw = read_bytes(path, JSON_BYTES)
    except FileNotFoundError:
        return {"status": MISSING, "error": f"no {name}: the job did not finish (or never started)"}
    except Unreadable as exc:
        return {"status": CORRUPT, "error": str(exc)}
    try:
        data = json.loads(raw)
    except (ValueError, RecursionError) as exc:  # bad JSON, bad UTF-8, absurd nesting, an integer of 4300+ digits
        reason = "empty" if not raw else f"not valid JSON ({str(exc).splitlines()[0][:120]})"
        return {"status": CORRUPT, "error": f"{name}: {reason}"}
    problem = payload_problem(data) or _bounds_problem(data)
    if problem is not None:
        return {"status": CORRUPT, "error": f"{name}: {problem}"}
    if nan_nulls and isinstance(data.get("metrics"), dict):
        data["metrics"] = {k: (math.nan if v is None else v) for k, v in data["metrics"].items()}
    return data


#: The most metrics a payload may have (heli writes about 45): a table gets a column for each.
MAX_METRICS = 1000
_INT64 = (-(1 << 63), (1 << 63) - 1)


def _bounds_problem(data: dict) -> str | None:
    """Why a payload of the right shape still cannot be read into a table, or None.

    Every integer in it must fit in 64 bits (a table's integer column, a float for
    ``heli diff``: ``10**400`` raised OverflowError there), and the metrics be at most
    ``MAX_METRICS``.
    """
    metrics = data.get("metrics")
    if isinstance(metrics, dict) and len(metrics) > MAX_METRICS:
        return f"metrics has {len(metrics)} entries, more than the {MAX_METRICS} heli reads"
    stack: list[tuple[str, object]] = [(key, value) for key, value in data.items()]
    while stack:  # not recursive: a deep nesting that json parsed must not overflow the stack here
        where, value = stack.pop()
        if isinstance(value, dict):
            stack.extend((f"{where}.{k}", v) for k, v in value.items())
        elif isinstance(value, list):
            stack.extend((f"{where}[{i}]", v) for i, v in enumerate(value))
        elif isinstance(value, int) and not isinstance(value, bool) and not _INT64[0] <= value <= _INT64[1]:
            return f"{where} is an integer of {len(str(abs(value)))} digits, outside the 64-bit range heli reads"
    return None


def read_metrics(run_dir: Path) -> dict:
    """``read_payload`` of the job folder's ``metrics.json``."""
    return read_payload(Path(run_dir) / METRICS)


def usable(payload: dict) -> bool:
    """The payload was read (not ``missing`` nor ``corrupt``)."""
    return payload.get("status") not in (MISSING, CORRUPT)


# --- the time series --------------------------------------------------------------------------------

def write_timeseries(run_dir: Path, frame, name: str = TIMESERIES) -> None:
    """A trajectory's table (``Trajectory.to_arrow`` or ``to_pandas``) as ``timeseries.parquet`` (or ``name``):
    plain-encoded floats (dictionary encoding finds nothing to share in a time series)."""
    write_parquet(Path(run_dir) / name, frame, dictionary=False)


def has_timeseries(run_dir: Path) -> bool:
    return (Path(run_dir) / TIMESERIES).is_file()


def read_timeseries(run_dir: Path):
    """The job's ``timeseries.parquet`` as a DataFrame; raises FileNotFoundError, ``safe_read.Unreadable``
    (not a regular file) or pyarrow's own types (a damaged file)."""
    import pandas as pd

    with open_binary(Path(run_dir) / TIMESERIES) as file:  # a regular file only (a FIFO would block the reader)
        return pd.read_parquet(file)


# --- Hydra's snapshot and the sweep's multirun.yaml ------------------------------------------------

def load_yaml(path: Path):
    """A YAML file heli or Hydra wrote, as plain data; None if it is absent or refused (``read_yaml``)."""
    try:
        return read_yaml(path)
    except (FileNotFoundError, Unreadable):
        return None


def _mapping(value) -> dict:
    return value if isinstance(value, dict) else {}


def read_overrides(folder: Path, payload: dict | None, expected=None) -> list[str]:
    """The job's overrides: from its payload (metrics.json), else ``.hydra/overrides.yaml``, else ``expected``."""
    if payload is not None and isinstance(payload.get("overrides"), list):
        return [str(o) for o in payload["overrides"]]
    recorded = load_yaml(Path(folder) / OVERRIDES_SNAPSHOT)
    if isinstance(recorded, list):
        return [str(o) for o in recorded]
    return list(expected or [])


def snapshot_choices(folder: Path, strict: bool = False) -> dict:
    """The job's config-group choices (``.hydra/hydra.yaml`` ``hydra.runtime.choices``); {} if absent or unreadable
    (``strict``: ``Unreadable`` for a hydra.yaml that is there but refused)."""
    path = Path(folder) / HYDRA_SNAPSHOT
    hydra = _mapping(_strict_yaml(path) if strict else load_yaml(path))
    return _mapping(_mapping(_mapping(hydra.get("hydra")).get("runtime")).get("choices"))


def _strict_yaml(path: Path):
    """``read_yaml(path)``, None if there is no such file."""
    try:
        return read_yaml(path)
    except FileNotFoundError:
        return None


def snapshot_config(folder: Path) -> dict:
    """The job's resolved config (``.hydra/config.yaml``) as plain data; {} if unreadable."""
    return _mapping(load_yaml(Path(folder) / CONFIG_SNAPSHOT))


def load_config_snapshot(folder: Path):
    """The job's ``.hydra/config.yaml`` as an OmegaConf config, read as ``read_yaml`` reads a file;
    raises FileNotFoundError, ``Unreadable``, or as ``OmegaConf.load`` does."""
    from omegaconf import OmegaConf

    return OmegaConf.load(io.StringIO(read_yaml_text(Path(folder) / CONFIG_SNAPSHOT)))


def saturation_limits(folder: Path):
    """(low, high) [V] from the job's ``.hydra/config.yaml``, or None when saturation is off or unreadable."""
    try:
        sat = load_config_snapshot(folder).saturation
        return ([float(v) for v in sat.low], [float(v) for v in sat.high]) if sat.enabled else None
    except Exception:  # no or a damaged snapshot: the caller goes without the limits
        return None


def read_sweep_file(sweep_dir: Path) -> dict:
    """A sweep's whole ``multirun.yaml`` (its ``hydra`` node, then the config) as plain data, read as
    ``read_yaml`` reads a file; raises FileNotFoundError, or ``Unreadable`` also when it is not a mapping."""
    data = read_yaml(Path(sweep_dir) / SWEEP_MARKER)
    if not isinstance(data, dict):
        raise Unreadable(f"{SWEEP_MARKER}: not a mapping (not the YAML Hydra writes)")
    return data


def read_sweep_record(sweep_dir: Path) -> dict:
    """The ``hydra`` node of a sweep's ``multirun.yaml`` as plain data; {} if absent or unreadable."""
    try:
        return _mapping(read_sweep_file(sweep_dir).get("hydra"))
    except (FileNotFoundError, Unreadable):
        return {}


def sweep_task_overrides(sweep_dir: Path) -> list[str]:
    """The overrides the sweep was launched with (``hydra.overrides.task`` of its multirun.yaml); [] if unreadable."""
    task = _mapping(read_sweep_record(sweep_dir).get("overrides")).get("task") or []
    return [str(o) for o in task] if isinstance(task, list) else []


# --- writing the snapshot ---------------------------------------------------------------------------

def write_snapshot(run_dir: Path, config: str, hydra: str, overrides: str) -> None:
    """The job's ``.hydra/`` snapshot: the texts of ``config.yaml``, ``hydra.yaml`` and ``overrides.yaml``
    (what Hydra's ``run_job`` writes), each whole or not at all (``_write_whole``), in that order.

    Raises OSError with the file or folder it could not write as ``filename``; a
    file written before it stays whole. A ``.hydra`` that is a symlink (a folder
    heli did not make) is refused: the snapshot stays inside the run folder.
    """
    folder = Path(run_dir) / SNAPSHOT
    folder.mkdir(exist_ok=True)
    if folder.is_symlink():
        raise OSError(errno.ENOTDIR, "a symlink, not a folder heli made", str(folder))
    for name, text in zip(SNAPSHOT_FILES, (config, hydra, overrides)):
        target = folder / name
        try:
            _write_whole(target, text)
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(target)) from exc


def _write_whole(target: Path, text: str) -> None:
    """``text`` (UTF-8) into ``target`` through a new temporary file beside it and a rename.

    Leaner than ``sinks.files.atomic_path`` (a sweep writes three of these a job,
    into a folder it just made): nothing to resolve, the permissions Hydra's own
    ``open`` gives (0666 less the umask), and a symlink at ``target`` is replaced,
    never followed out of the folder.
    """
    tmp = target.with_name(f".{target.name}.{os.urandom(4).hex()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        with open(fd, "w", encoding="utf-8") as file:
            file.write(text)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
