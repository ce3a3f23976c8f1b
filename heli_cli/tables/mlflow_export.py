"""Runs and sweeps as MLflow runs in a local store (``heli export mlflow``).

Each finished job folder becomes one MLflow run: every key of its resolved config
(``.hydra/config.yaml``, flattened: ``controller.c1``, ``sim.T``) and its overrides
(config-group choices such as ``case`` included; for a sweep, every swept key, with the
value a job used when it did not override it) as params, its numeric metrics and
``wall_time_s`` as metrics, its recorded time series (``timeseries.parquet``, or a
study's worst scenario) as metric histories ``ts/<signal>`` (step = the sample's index
in the file, at most ``CURVE_POINTS`` samples a signal: every k-th and the last; non-finite
samples left out), its labels as tags (``heli.tags``, ``mlflow.note.content``), status, error, provenance and
paths as ``heli.*`` tags (the git commit also as ``mlflow.source.git.commit``),
and as artifacts ``metrics.json``, the ``.hydra/`` snapshot (under ``hydra/``),
``recording.rrd``, the figures in the folder (``*.png``, ``*.pdf``, ``*.svg`` and
``figures/``) and, if asked, the time series. A sweep is a parent run holding
its table, ``multirun.yaml``, its figures and its study outputs (``tables/``,
``figures/``); its jobs are nested under it (``mlflow.parentRunId``). heli
statuses map to MLflow's: a result (``ok``, ``diverged``, ``barrier_crossed``,
``solver_failed``) ``FINISHED``, ``error`` ``FAILED``, ``interrupted``
``KILLED``; unfinished and damaged jobs are skipped.

Exporting again adds only what is new: a run already in the experiment with the
same path and the same ``metrics.json`` (tag ``heli.record``, a hash of the file)
is skipped; a job resumed since gets a new run. ``heli.record`` is logged last,
after every artifact and the run's end status: an export is complete or is done
again. A run of the path without it, or still ``RUNNING`` (an export killed
midway), is deleted and made afresh; one whose export raised is deleted at once.

Stores: ``sqlite:///PATH.db``, a folder (``file:PATH`` or a plain path; MLflow 3
keeps the folder store in maintenance mode, heli opts in for the call), or a tracking
server on this machine, ``http://127.0.0.1:PORT`` (``localhost``, ``[::1]``; a remote
server through a tunnel, ``ssh -L PORT:HOST:PORT``): no other host, no credentials in
the URI. Anything else is refused before mlflow is imported. MLflow's telemetry is
switched off, logging is synchronous, and a server's requests are bounded
(``HTTP_LIMITS``: a dead server is one error line after about a minute at most,
not MLflow's four minutes of retries; the user's own ``MLFLOW_HTTP_REQUEST_*``
settings win). Artifacts of a
new experiment in a SQLite store go to ``mlartifacts/`` beside the database
(MLflow's own default would be ``./mlruns`` in the working directory). An existing
SQLite file must be empty or MLflow's own (``check_sqlite``, read with the
standard library before MLflow opens it): MLflow never adds its tables to another
program's database.
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import stat
from contextlib import closing, contextmanager
from typing import NamedTuple
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlparse

from heli_cli.errors import KeyedError
from heli_cli.overrides import label as overrides_label
from heli_cli.sim.trajectory import STATUSES
from heli_cli.sinks import run_folder
from heli_cli.sinks.run_folder import CORRUPT, MISSING, SWEEP_MARKER, TABLE_NAMES, job_number, read_payload
from heli_cli.tables.collect import FAILED, effective_value, find_jobs, read_job

EXTRA = "install the extra: pip install 'heli[mlflow]' (from a checkout: pip install -e '.[mlflow]')"
#: heli status -> MLflow run status.
RUN_STATUS = {**dict.fromkeys(STATUSES, "FINISHED"), "error": "FAILED", "interrupted": "KILLED"}
#: Bare words MLflow reads as remote services, not as folder names.
_REMOTE_WORDS = ("databricks", "databricks-uc", "uc")
_NAME = re.compile(r"[^/\w.\- :]")  # what MLflow allows in param and metric names
_MAX_PARAM, _MAX_TAG, _BATCH = 6000, 8000, 100
#: The most samples of each recorded signal exported as a metric history.
CURVE_POINTS = 500
#: MLflow's metric-history batch: at most 1000 metric values a log_batch call.
_CURVE_BATCH = 1000
#: Sweep-level files a parent run holds, besides its figures and the study folders (run_folder.STUDY_DIRS).
_SWEEP_FILES = (*TABLE_NAMES, SWEEP_MARKER)
#: The tag logged last on a run heli exports: its presence (and an end status) means the export is complete.
RECORD_TAG = "heli.record"
#: Tables every MLflow SQLite store has, whatever its version.
MLFLOW_TABLES = frozenset({"alembic_version", "experiments", "runs", "metrics", "params", "tags"})
#: Seconds ``check_sqlite`` waits for a database another process holds locked.
SQLITE_TIMEOUT_S = 2.0
#: A tracking server's request bounds, unless the user set them: seconds a request may wait for the server
#: (each), retries after a failure, and the retries' backoff factor (urllib3's: 1 s, then 2 s).
HTTP_LIMITS = {"MLFLOW_HTTP_REQUEST_TIMEOUT": "20", "MLFLOW_HTTP_REQUEST_MAX_RETRIES": "2",
               "MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR": "1"}
#: Seconds ``check_server`` waits for a tracking server's ``/health`` before anything else is done.
PROBE_TIMEOUT_S = 10.0
#: The hosts of a tracking server heli sends runs to: this machine's only.
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


class MlflowMissing(RuntimeError):
    """The optional dependency is not installed."""


class ServerUnreachable(RuntimeError):
    """No MLflow tracking server answers at the URI (one line: the URI and why)."""


@dataclass(frozen=True)
class Store:
    uri: str  #: what MLflow is given
    kind: str  #: "sqlite", "file" or "http" (a tracking server)
    artifact_root: str | None  #: for a new experiment (None: MLflow's default: inside a folder store, a server's own)


@dataclass
class ExportResult:
    experiment_id: str
    exported: list[str] = field(default_factory=list)  #: run ids made now (parents included)
    already: int = 0
    skipped: list[str] = field(default_factory=list)  #: one line each: what was not exported and why


def parse_store(uri: str) -> Store:
    """``--tracking-uri`` -> a Store; KeyedError for anything but a local file or SQLite store or a tracking server
    on this machine."""
    key = "--tracking-uri"
    text = str(uri).strip()
    allowed = ("allowed: sqlite:///PATH.db, file:PATH, a folder path, or a tracking server on this machine, "
               "http://127.0.0.1:PORT (a remote one through a tunnel: ssh -L PORT:HOST:PORT)")
    if not text:
        raise KeyedError(key, f"empty; {allowed}")
    parsed = urlparse(text)
    scheme = parsed.scheme.lower()
    if scheme == "sqlite":
        if parsed.netloc or not text.lower().startswith("sqlite:///"):
            raise KeyedError(key, f"{text!r}: a SQLite store is sqlite:///relative.db or sqlite:////absolute.db")
        raw = unquote(text[len("sqlite:///"):])
        if not raw or raw.startswith(":memory:") or "?" in raw:
            raise KeyedError(key, f"{text!r}: needs a database file path (no :memory:, no query); {allowed}")
        db = Path(raw).expanduser().absolute()
        if db.is_dir():
            raise KeyedError(key, f"{text!r}: {db} is a folder, not a database file")
        return Store(f"sqlite:///{db}", "sqlite", (db.parent / "mlartifacts").as_uri())
    if scheme in ("http", "https"):
        return _server(text, parsed, allowed)
    if scheme == "file":
        if parsed.netloc not in ("", "localhost"):
            raise KeyedError(key, f"{text!r}: a file store must be on this machine; {allowed}")
        folder = Path(unquote(parsed.path)).expanduser().absolute()
    elif text.lower() in _REMOTE_WORDS:
        raise KeyedError(key, f"{text!r} names a remote MLflow service; {allowed}")
    elif scheme == "":
        folder = Path(text).expanduser().absolute()
    else:
        raise KeyedError(key, f"{text!r}: scheme {scheme!r} is not a local store; {allowed}")
    if folder.exists() and not folder.is_dir():
        raise KeyedError(key, f"{text!r}: {folder} is not a folder")
    return Store(folder.as_uri(), "file", None)


def _server(text: str, parsed, allowed: str) -> Store:
    """An ``http(s)://`` tracking server: on a loopback host, with no credentials, query or fragment."""
    key = "--tracking-uri"
    try:
        host, port = parsed.hostname, parsed.port
    except ValueError as exc:
        raise KeyedError(key, f"{text!r}: {exc}; {allowed}") from None
    if parsed.username is not None or parsed.password is not None:
        raise KeyedError(key, f"{text!r}: no credentials in the URI (MLflow reads MLFLOW_TRACKING_USERNAME and "
                              "MLFLOW_TRACKING_PASSWORD)")
    if parsed.query or parsed.fragment or parsed.params:
        raise KeyedError(key, f"{text!r}: a server URI has no query or fragment; {allowed}")
    if host not in LOOPBACK_HOSTS:
        raise KeyedError(key, f"{text!r}: {host or 'no host'} is not this machine; {allowed}")
    shown = f"[{host}]" if ":" in host else host
    netloc = shown if port is None else f"{shown}:{port}"
    return Store(f"{parsed.scheme.lower()}://{netloc}{parsed.path.rstrip('/')}", "http", None)


def check_server(store: Store, timeout: float = PROBE_TIMEOUT_S) -> None:
    """ServerUnreachable unless the tracking server's ``/health`` answers within ``timeout`` seconds: a dead
    or wrong server is one line before mlflow is imported, not MLflow's retries."""
    import urllib.error
    import urllib.request

    try:
        with urllib.request.urlopen(f"{store.uri}/health", timeout=timeout) as reply:
            reply.read(64)
    except (urllib.error.URLError, OSError, ValueError) as exc:
        reason = getattr(exc, "reason", None) or exc
        raise ServerUnreachable(f"{store.uri}: no MLflow tracking server answers ({reason}); nothing exported") from None


def check_sqlite(db: Path) -> None:
    """Refuse, with KeyedError naming ``--tracking-uri``, a database MLflow would add its tables to.

    Allowed: no file yet, an empty file or database, or an MLflow store (``MLFLOW_TABLES``).
    Read with the standard library's sqlite3, read-only, waiting at most ``SQLITE_TIMEOUT_S``
    for a lock; only a regular file is opened (a FIFO would block the open).
    """
    import sqlite3

    key = "--tracking-uri"
    try:
        st = os.stat(db)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise KeyedError(key, f"{db}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise KeyedError(key, f"{db} is not a regular file; give a new file or an MLflow SQLite store")
    if st.st_size == 0:
        return
    try:
        with closing(sqlite3.connect(f"{db.as_uri()}?mode=ro", uri=True, timeout=SQLITE_TIMEOUT_S)) as con:
            tables = {row[0] for row in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    except sqlite3.Error as exc:
        raise KeyedError(key, f"{db} cannot be read as a SQLite database ({exc}); nothing written") from None
    if tables and not MLFLOW_TABLES <= tables:
        shown = ", ".join(sorted(tables)[:5]) + (", ..." if len(tables) > 5 else "")
        raise KeyedError(key, f"{db} is a database that is not an MLflow store (tables: {shown}); nothing written; "
                              "give a new file or an MLflow SQLite store")


@contextmanager
def _mlflow_env(store: Store):
    """MLflow imported and called without telemetry, async logging, printed run links or chatty INFO logs; a folder
    store allowed; a server's requests bounded (``HTTP_LIMITS``)."""
    import logging

    os.environ["MLFLOW_DISABLE_TELEMETRY"] = "true"  # read when mlflow is imported: no network, ever
    saved = {k: os.environ.get(k) for k in ("MLFLOW_ALLOW_FILE_STORE", "MLFLOW_ENABLE_ASYNC_LOGGING",
                                            "MLFLOW_SUPPRESS_PRINTING_URL_TO_STDOUT", *HTTP_LIMITS)}
    os.environ["MLFLOW_ENABLE_ASYNC_LOGGING"] = "false"
    os.environ["MLFLOW_SUPPRESS_PRINTING_URL_TO_STDOUT"] = "true"  # heli's own line says what was exported
    if store.kind == "file":
        os.environ["MLFLOW_ALLOW_FILE_STORE"] = "true"
    if store.kind == "http":
        for name, value in HTTP_LIMITS.items():
            os.environ.setdefault(name, value)
    loggers = [logging.getLogger(n) for n in ("mlflow", "alembic")]
    levels = [lg.level for lg in loggers]
    try:
        try:
            import mlflow  # noqa: F401
            from mlflow.tracking import MlflowClient  # noqa: F401
        except ImportError as exc:
            raise MlflowMissing(f"mlflow is not installed ({exc.name or exc}); {EXTRA}") from None
        for lg in loggers:  # after the import: mlflow sets its own level when imported
            lg.setLevel(logging.WARNING)
        yield
    finally:
        for lg, level in zip(loggers, levels):
            lg.setLevel(level)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _regular(path: Path) -> bool:
    try:
        return stat.S_ISREG(os.lstat(path).st_mode)
    except OSError:
        return False


def _name(key: str) -> str:
    """A param or metric name MLflow accepts (``controller/nominal`` stays, other characters become ``_``)."""
    return _NAME.sub("_", key).strip("/")[:250] or "_"


def _text(value, limit: int) -> str:
    text = "" if value is None else str(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _number(value) -> float | None:
    if isinstance(value, bool):
        return float(value)
    if isinstance(value, (int, float)) and math.isfinite(value):
        return float(value)
    return None


def _record_hash(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def _time_ms(path: Path) -> int:
    return int(os.lstat(path).st_mtime * 1000)


def _artifacts(folder: Path, timeseries: bool, recording: bool) -> list[tuple[Path, str | None]]:
    """(local file, artifact folder) for a job folder: regular files only, never through a symlink."""
    out = [(folder / run_folder.METRICS, None)]
    out += [(folder / run_folder.SNAPSHOT / n, "hydra") for n in run_folder.SNAPSHOT_FILES]
    if recording:
        out.append((folder / run_folder.RECORDING, None))
    out += [(folder / n, None) for n in run_folder.STUDY_FILES[1:]]  # mc_summary.json: small
    if timeseries:
        out += [(folder / n, None) for n in (*run_folder.TIMESERIES_FILES, *run_folder.STUDY_FILES[:1])]
    out += [(p, None) for p in sorted(folder.iterdir()) if p.suffix.lower() in run_folder.FIGURE_SUFFIXES]
    out += _folder_files(folder / run_folder.FIGURE_DIR, run_folder.FIGURE_DIR)
    return [(p, where) for p, where in out if _regular(p)]


def _folder_files(folder: Path, where: str) -> list[tuple[Path, str]]:
    if folder.is_symlink() or not folder.is_dir():
        return []
    return [(p, where) for p in sorted(folder.iterdir()) if _regular(p)]


class Exported(NamedTuple):
    """A run heli exported into the experiment before."""

    record: str  #: its ``heli.record`` ("" if the export did not get that far)
    run_id: str
    complete: bool  #: ``heli.record`` logged and the run ended: every artifact is there


def _existing(client, experiment_id: str) -> dict[str, list[Exported]]:
    """heli.path -> the runs heli exported into the experiment before for it."""
    found, token = {}, None
    while True:
        page = client.search_runs([experiment_id], max_results=1000, page_token=token)
        for run in page:
            tags = run.data.tags
            if "heli.path" in tags:
                complete = RECORD_TAG in tags and run.info.status in ("FINISHED", "FAILED", "KILLED")
                found.setdefault(tags["heli.path"], []).append(
                    Exported(tags.get(RECORD_TAG, ""), run.info.run_id, complete))
        token = page.token
        if not token:
            return found


def _redo(client, existing: dict, key: str) -> None:
    """Delete the incomplete runs of ``key`` (an export killed midway): the one made next replaces them."""
    for run in existing.get(key, []):
        if not run.complete:
            client.delete_run(run.run_id)
    existing[key] = [run for run in existing.get(key, []) if run.complete]


@contextmanager
def _new_run(client, experiment_id: str, start_time, run_name: str):
    """A fresh MLflow run; deleted again if its export raises (a kill leaves it incomplete: ``_redo``)."""
    run = client.create_run(experiment_id, start_time=start_time, run_name=run_name)
    try:
        yield run.info.run_id
    except Exception:
        try:
            client.delete_run(run.info.run_id)
        except Exception:  # noqa: BLE001  the store failed: the next export redoes the run all the same
            pass
        raise


def _experiment(client, store: Store, name: str) -> str:
    found = client.get_experiment_by_name(name)
    if found is None:
        return client.create_experiment(name, artifact_location=store.artifact_root)
    if found.lifecycle_stage != "active":
        raise KeyedError("--experiment", f"{name!r} is deleted in this store; restore it in MLflow or choose another name")
    return found.experiment_id


def _log(client, run_id: str, params: dict, metrics: dict, tags: dict, when: int) -> None:
    from mlflow.entities import Metric, Param, RunTag

    params = [Param(k, _text(v, _MAX_PARAM)) for k, v in params.items()]
    metrics = [Metric(k, v, when, 0) for k, v in metrics.items()]
    tags = [RunTag(k, _text(v, _MAX_TAG)) for k, v in tags.items()]
    for i in range(0, max(len(params), len(metrics), len(tags)), _BATCH):
        client.log_batch(run_id, metrics=metrics[i:i + _BATCH], params=params[i:i + _BATCH], tags=tags[i:i + _BATCH],
                         synchronous=True)


def flat_config(folder: Path) -> dict[str, str]:
    """The job's resolved config (``.hydra/config.yaml``) as ``{"sim.T": "40.0", "controller.c1": "[10,15]"}``:
    one entry per leaf, a list as one value, written as an override writes it."""
    from heli_cli.tables.collect import config_text

    out: dict[str, str] = {}
    stack = [("", run_folder.snapshot_config(folder))]
    while stack:
        prefix, node = stack.pop()
        for key, value in node.items():
            name = f"{prefix}{key}"
            if isinstance(value, dict) and value:
                stack.append((f"{name}.", value))
            else:
                out[name] = config_text(value) if value is not None else "null"
    return dict(sorted(out.items()))


def curves(folder: Path, points: int = CURVE_POINTS) -> dict[str, list[tuple[int, float]]]:
    """Each recorded signal of the job (``timeseries.parquet``, else a study's worst scenario) as
    ``[(step, value), ...]``: every k-th sample and the last, at most ``points``, finite values only."""
    import pyarrow.parquet as pq

    from heli_cli.sinks.safe_read import open_binary

    for name in run_folder.TIMESERIES_FILES:
        path = folder / name
        if _regular(path):
            with open_binary(path) as file:
                table = pq.read_table(file)
            break
    else:
        return {}
    rows = table.num_rows
    if not rows:
        return {}
    step = max(1, math.ceil(rows / points))
    picked = sorted(set(range(0, rows, step)) | {rows - 1})
    out = {}
    for column in table.column_names:
        if column == "t":
            continue
        values = table.column(column).to_pylist()
        samples = [(i, float(values[i])) for i in picked
                   if isinstance(values[i], (int, float)) and not isinstance(values[i], bool) and math.isfinite(values[i])]
        if samples:
            out[_name(f"ts/{column}")] = samples
    return out


def _log_curves(client, run_id: str, histories: dict, when: int) -> None:
    from mlflow.entities import Metric

    points = [Metric(name, value, when, step) for name, samples in histories.items() for step, value in samples]
    for i in range(0, len(points), _CURVE_BATCH):
        client.log_batch(run_id, metrics=points[i:i + _CURVE_BATCH], synchronous=True)


def _job_fields(job, payload: dict, swept: list[str], cache: dict) -> tuple[dict, dict, dict, str]:
    """params, metrics, tags and run name of one finished job."""
    record = read_job(job)
    own = record["overrides"]
    params = {_name(k): v for k, v in flat_config(job.path).items()}
    for key in own:
        params[_name(key)] = own[key]
    for key in swept:
        value = own[key] if key in own else effective_value(job.path, key, cache)
        if value is not None:
            params[_name(key)] = value
    metrics = {}
    for key, value in record["metrics"].items():
        number = _number(value)
        if number is not None:
            metrics[_name(key)] = number
    wall = _number(payload.get("wall_time_s"))
    if wall is not None:
        metrics["wall_time_s"] = wall
    tags = {"heli.status": record["status"], "heli.path": str(job.path.resolve()),
            "heli.overrides": " ".join(payload.get("overrides") or [])}
    for key in ("error", "message"):
        if record.get(key):
            tags[f"heli.{key}"] = record[key]
    for key, value in record["provenance"].items():
        if value is not None and key != "wall_time_s":
            tags[f"heli.{key}"] = value
    texts = {k: v for k, v in record["metrics"].items() if isinstance(v, str)}
    tags.update({f"heli.metric.{_name(k)}": v for k, v in texts.items()})
    ran_on = (payload.get("provenance") or {}).get("host")
    if isinstance(ran_on, str) and ran_on:
        tags["heli.host"] = ran_on  # where the job ran
    if record["provenance"].get("git_commit"):
        tags["mlflow.source.git.commit"] = record["provenance"]["git_commit"]
    if job.sweep is not None:
        tags["heli.sweep"], tags["heli.job"] = str(job.sweep.resolve()), job_number(job.path)
    name = payload.get("name") if isinstance(payload.get("name"), str) and payload.get("name") else None
    user_tags = payload.get("tags")
    if isinstance(user_tags, list):
        tags["heli.tags"] = ",".join(map(str, user_tags))
    elif isinstance(user_tags, dict):
        tags.update({f"heli.tag.{_name(str(k))}": v for k, v in user_tags.items()})
    if isinstance(payload.get("notes"), str) and payload["notes"]:
        tags["mlflow.note.content"] = payload["notes"]
    if name is None:
        name = job.path.name if job.sweep is not None else overrides_label(payload.get("overrides") or [])
    return params, metrics, tags, name


def _swept_keys(jobs) -> dict:
    """Per sweep (None: single runs) the override keys of its jobs, in order."""
    keys: dict = {}
    for job in jobs:
        group = keys.setdefault(job.sweep, {})
        for key in read_job(job)["overrides"]:
            group.setdefault(key, None)
    return {k: list(v) for k, v in keys.items()}


def export_runs(paths, tracking_uri: str, experiment: str = "heli", timeseries: bool = False,
                recording: bool = True, with_curves: bool = True) -> ExportResult:
    """Export every finished job under ``paths`` (run, sweep or outputs folders) into the store.

    Raises KeyedError for a bad ``--tracking-uri`` or ``--experiment`` (before mlflow is
    imported, for the URI), ServerUnreachable for a tracking server that does not answer,
    MlflowMissing if mlflow is not installed, FileNotFoundError for a path that does not exist.
    """
    store = parse_store(tracking_uri)
    if not experiment or len(experiment) > 500:
        raise KeyedError("--experiment", "needs a name of 1..500 characters")
    if store.kind == "sqlite":
        check_sqlite(Path(store.uri[len("sqlite:///"):]))
    all_jobs = find_jobs(paths)  # with the sweeps' never-started jobs: they count in the parent's n_failed
    if not all_jobs:
        raise KeyedError("PATH", f"no runs or sweeps under {', '.join(map(str, paths))}")
    if store.kind == "http":
        check_server(store)
    with _mlflow_env(store):
        from mlflow.tracking import MlflowClient

        if store.kind == "sqlite":
            Path(store.uri[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
        client = MlflowClient(tracking_uri=store.uri, registry_uri=store.uri)
        result = ExportResult(_experiment(client, store, experiment))
        existing = _existing(client, result.experiment_id)
        swept = _swept_keys([j for j in all_jobs if j.path.exists()])
        parents: dict = {}
        cache: dict = {}
        for job in all_jobs:
            if job.problem is not None:  # the row of a sweep whose multirun.yaml is corrupt
                result.skipped.append(f"{job.path}: {job.problem}; its jobs are exported from the folders found")
                continue
            if not job.path.exists():
                result.skipped.append(f"{job.path}: no job folder (never started, or deleted); not exported")
                continue
            payload = read_payload(job.path / run_folder.METRICS) if _regular(job.path / run_folder.METRICS) else {
                "status": MISSING}
            if payload["status"] in (MISSING, CORRUPT):
                why = "not finished" if payload["status"] == MISSING else payload.get("error", "damaged")
                result.skipped.append(f"{job.path}: {why}; not exported")
                continue
            key, digest = str(job.path.resolve()), _record_hash(job.path / run_folder.METRICS)
            if any(run.complete and run.record == digest for run in existing.get(key, [])):
                result.already += 1
                continue
            _redo(client, existing, key)
            params, metrics, tags, name = _job_fields(job, payload, swept.get(job.sweep, []), cache)
            if job.sweep is not None:
                tags["mlflow.parentRunId"] = _parent(client, result, existing, parents, job.sweep, all_jobs)
            end = _time_ms(job.path / run_folder.METRICS)
            start = end - int(1000 * (metrics.get("wall_time_s") or 0.0))
            with _new_run(client, result.experiment_id, start, name) as run_id:
                _log(client, run_id, params, metrics, tags, end)
                if with_curves:
                    _log_curves(client, run_id, curves(job.path), end)
                for local, where in _artifacts(job.path, timeseries, recording):
                    client.log_artifact(run_id, str(local), where)
                client.set_terminated(run_id, RUN_STATUS.get(payload["status"], "FAILED"), end_time=end)
                client.set_tag(run_id, RECORD_TAG, digest)  # last: the export of this run is complete
            result.exported.append(run_id)
    return result


def _parent(client, result: ExportResult, existing: dict, parents: dict, sweep: Path, all_jobs) -> str:
    """The run id of the sweep's parent run: found in the store, or made now with the sweep's files."""
    key = str(sweep.resolve())
    if key in parents:
        return parents[key]
    done = [run for run in existing.get(key, []) if run.complete]
    if done:
        parents[key] = done[0].run_id
        return parents[key]
    _redo(client, existing, key)
    jobs = [j for j in all_jobs if j.sweep == sweep]
    statuses = [read_payload(j.path / run_folder.METRICS)["status"] for j in jobs]
    marker = sweep / SWEEP_MARKER
    when = _time_ms(marker) if _regular(marker) else None
    ends = [_time_ms(j.path / run_folder.METRICS) for j in jobs if _regular(j.path / run_folder.METRICS)]
    files = [sweep / n for n in _SWEEP_FILES]
    files += [p for p in sorted(sweep.iterdir()) if p.suffix.lower() in run_folder.FIGURE_SUFFIXES]
    with _new_run(client, result.experiment_id, when, "/".join(sweep.resolve().parts[-2:])) as run_id:
        tags = {"heli.path": key, "heli.kind": "sweep"}
        _log(client, run_id, {}, {"n_jobs": float(len(statuses)), "n_failed": float(sum(s in FAILED for s in statuses))},
             tags, when or 0)
        for path in files:
            if _regular(path):
                client.log_artifact(run_id, str(path))
        for folder in run_folder.STUDY_DIRS:
            for local, where in _folder_files(sweep / folder, folder):
                client.log_artifact(run_id, str(local), where)
        client.set_terminated(run_id, "FINISHED", end_time=max(ends) if ends else None)
        client.set_tag(run_id, RECORD_TAG, "sweep")  # last: the parent's export is complete
    parents[key] = run_id
    result.exported.append(run_id)
    return run_id
