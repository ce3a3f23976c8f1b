"""The run index: one SQLite row per job folder under a results root, a cache the folders stay the truth of.

Where it lives (``tables.index_place``): ``<root>/.heli-index.sqlite``, ``root`` being
the results folder a reader is given (``outputs``), only inside the working directory;
on a network filesystem (NFS, Lustre, ...: SQLite's locks are not safe there) one file
per host, ``.heli-index-<host>.sqlite``, that only readers on that host write. Why
SQLite and how many writers share it: ``docs/run-index.md``.

Tables: ``runs``, one row per job folder: the ``FIXED`` columns, the folder's ``metrics.json``
or ``status.json`` size and mtime (they tell a changed folder), and two columns per key
(every metric, every overridden config key, scalar provenance; a key's effective value,
looked up from the snapshot when a query needs it): ``k<N>_n`` its number (or NULL) and
``k<N>_t`` its text as written; ``keys`` maps each key to its ``k<N>`` (a name heli
makes, never the key's own text); ``meta`` holds the schema version.

Feeding: ``record_finished`` (the hook at the end of ``launch/job.py``'s writer) adds a job
whose ``metrics.json`` was just written, only to an index that already exists on a local
disk; ``sync`` brings an index up to date with the folders (new, changed, deleted), reading
only the folders whose marker file changed; ``rebuild`` starts it afresh.

Querying: ``query`` takes ``tables.query`` conditions (``KEY=V``, ``KEY<V``, ...), sort keys
and columns; every value is a bound parameter and every column name is either one of
``FIXED`` (a whitelisted SQL column) or a key found in ``keys``, whose column name heli
made: no text of the user's (nor of a folder's) becomes SQL.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
import sys
from dataclasses import dataclass
from pathlib import Path

from heli_cli.config.identity import KEYS as LABEL_KEYS
from heli_cli.config.identity import override_labels, payload_labels
from heli_cli.overrides import split_override
from heli_cli.sinks import live_status
from heli_cli.sinks.run_folder import METRICS, STATUS, is_sweep, job_number, read_payload, usable
from heli_cli.tables.index_place import INDEX_NAME, index_file, on_network_fs, results_root

SCHEMA_VERSION = 4
#: Milliseconds a writer waits for another's lock before giving up (the index is a cache: it is synced later).
BUSY_MS = 2000
#: A row's status as shown: a ``running`` row whose heartbeat stopped reads ``stale`` (``_live_state_sql``, registered on
#: every connection), so ``--where status=running`` finds the live jobs and ``status=stale`` the stopped ones.
_LIVE_STATUS = ("(CASE WHEN status = 'running' THEN heli_live_state(host, pid, heartbeat, beat_every) "
                "ELSE status END)")
#: The statuses only the live status tells apart.
_LIVE = (live_status.RUNNING, live_status.STALE)
#: Columns of ``runs`` a query may name, each its SQL column (a whitelist: nothing else is spliced in).
FIXED = {"path": "path", "sweep": "sweep", "job": "job", "status": _LIVE_STATUS, "error": "error", "message": "message",
         "name": "name", "tags": "tags", "notes": "notes", "host": "host", "pid": "pid", "started": "started",
         "heartbeat": "heartbeat", "finished": "finished", "wall_time_s": "wall_time_s", "config_hash": "config_hash",
         "overrides": "overrides"}
_TEXT_FIXED = {"path", "sweep", "status", "error", "message", "name", "tags", "notes", "host", "config_hash", "overrides"}
_SQL_OPS = {"=": "=", "!=": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY, path TEXT UNIQUE NOT NULL, sweep TEXT, job INTEGER,
    status TEXT, error TEXT, message TEXT, name TEXT, tags TEXT, notes TEXT,
    host TEXT, pid INTEGER, started REAL, heartbeat REAL, beat_every REAL, finished REAL, wall_time_s REAL,
    config_hash TEXT, overrides TEXT, marker TEXT, mtime_ns INTEGER, size INTEGER);
CREATE TABLE IF NOT EXISTS keys (key TEXT PRIMARY KEY, col TEXT UNIQUE NOT NULL, kind TEXT NOT NULL,
    filled INTEGER NOT NULL DEFAULT 0);
CREATE INDEX IF NOT EXISTS runs_sweep ON runs (sweep, job);
"""


class IndexError_(RuntimeError):
    """The index file cannot be opened or used (its reason in one line)."""


# --- opening ----------------------------------------------------------------------------------------

def connect(file: Path | None, fresh: bool = False) -> sqlite3.Connection:
    """The index at ``file`` (created if absent; None: in memory), WAL, ``busy_timeout``; raises IndexError_.
    ``fresh``: an index of another schema is emptied and made anew (a rebuild follows), not refused."""
    target = ":memory:" if file is None else str(file)
    if file is not None and file.is_symlink():
        raise IndexError_(f"{file}: a symlink, not an index heli made")
    try:
        db = sqlite3.connect(target, timeout=BUSY_MS / 1000, isolation_level=None, check_same_thread=False)
        db.execute(f"PRAGMA busy_timeout = {int(BUSY_MS)}")
        if file is not None:
            mode = "delete" if on_network_fs(file.parent) else "wal"
            db.execute(f"PRAGMA journal_mode = {mode}")
            db.execute("PRAGMA synchronous = NORMAL")
            db.execute("PRAGMA mmap_size = 268435456")  # a scan of a long index reads its pages mapped
        db.execute("PRAGMA cache_size = -65536")  # KiB: a 100 000-row index's pages stay in memory between scans
        db.create_function("heli_live_state", 4, _live_state_sql)
        db.executescript(_SCHEMA)
        version = db.execute("SELECT value FROM meta WHERE key='schema'").fetchone()
        if version is not None and version[0] != str(SCHEMA_VERSION) and fresh:
            db.executescript("DROP TABLE runs; DROP TABLE keys; DROP TABLE meta;" + _SCHEMA)
            version = None
        if version is None:
            db.execute("INSERT OR REPLACE INTO meta VALUES ('schema', ?)", (str(SCHEMA_VERSION),))
        elif version[0] != str(SCHEMA_VERSION):
            db.close()
            raise IndexError_(f"{file}: index of another heli (schema {version[0]}); rebuild it with heli runs --reindex")
    except sqlite3.Error as exc:
        raise IndexError_(f"{file}: {exc}") from None
    return db


# --- one job folder -> one row ----------------------------------------------------------------------

@dataclass(frozen=True)
class Marker:
    """Which file tells the folder's state (metrics.json, else status.json), and its size and mtime."""

    name: str | None
    mtime_ns: int
    size: int


def marker(folder: Path) -> Marker:
    for name in (METRICS, STATUS):
        try:
            st = os.stat(folder / name)
        except OSError:
            continue
        return Marker(name, st.st_mtime_ns, st.st_size)
    return Marker(None, 0, 0)


def _cell(value):
    """(num, text) of a value: a number also as text, a bool as true/false, anything else as text."""
    if isinstance(value, bool):
        return (1.0 if value else 0.0), ("true" if value else "false")
    if isinstance(value, (int, float)):
        number = float(value)
        return (None if math.isnan(number) else number), repr(value) if isinstance(value, float) else str(value)
    if value is None:
        return None, None
    text = str(value)
    try:
        number = float(text)
    except ValueError:
        number = None
    return (number if number is not None and math.isfinite(number) else None), text


def folder_row(folder: Path, payload: dict | None = None, mark: Marker | None = None) -> tuple[dict, list]:
    """(the ``runs`` row, the ``vals`` rows) of a job folder; ``payload``: its metrics.json as just written."""
    folder = Path(os.path.realpath(folder))
    mark = marker(folder) if mark is None else mark
    sweep = folder.parent if is_sweep(folder.parent) else None
    row = {"path": str(folder), "sweep": None if sweep is None else str(sweep),
           "job": job_number(folder) if sweep is not None else None, "marker": mark.name, "mtime_ns": mark.mtime_ns,
           "size": mark.size, "host": None, "pid": None, "started": None, "heartbeat": None, "beat_every": None,
           "finished": None}
    if payload is None and mark.name == METRICS:
        payload = read_payload(folder / METRICS)
    vals: list = []
    if payload is None:  # running, or killed: status.json, else nothing yet
        live = live_status.read_status(folder) if mark.name == STATUS else None
        row.update(status=live_status.RUNNING if live else "missing", error=None, message=None)
        if live:
            row.update(host=live["host"], pid=live["pid"], started=live["started"], heartbeat=live["heartbeat"],
                       beat_every=live.get("every"))
        overrides = _snapshot_overrides(folder)
    else:
        row.update(status=payload["status"], error=payload.get("error"), message=payload.get("message") or None,
                   finished=mark.mtime_ns / 1e9 if mark.name else None)
        overrides = [str(o) for o in payload.get("overrides") or []] if usable(payload) else _snapshot_overrides(folder)
        if usable(payload):
            prov = payload.get("provenance") or {}
            row.update(wall_time_s=payload.get("wall_time_s"), config_hash=prov.get("config_hash"),
                       host=prov["host"] if isinstance(prov.get("host"), str) else None)
            if isinstance(payload.get("wall_time_s"), (int, float)) and row["finished"]:
                row["started"] = row["finished"] - payload["wall_time_s"]
            for key, value in (payload.get("metrics") or {}).items():
                if key != "status":
                    vals.append((key, "metric", *_cell(value)))
            for key, value in (prov.get("seeds") or {}).items():
                vals.append((f"seed_{key}", "provenance", *_cell(value)))
            for key in ("heli_version", "git_commit", "git_dirty"):
                if key in prov:
                    vals.append((key, "provenance", *_cell(prov[key])))
            row.update(payload_labels(payload))
    pairs = [split_override(o) for o in overrides]
    if payload is None or not usable(payload):
        row.update(override_labels(dict(pairs)))
    vals.extend((key.lstrip("+~"), "override", *_cell(value)) for key, value in pairs if key not in LABEL_KEYS)
    row["overrides"] = json.dumps(overrides)
    row.setdefault("wall_time_s", None)
    row.setdefault("config_hash", None)
    for key in LABEL_KEYS:
        row.setdefault(key, None)
    return row, list({v[0]: v for v in vals}.values())


def _snapshot_overrides(folder: Path) -> list[str]:
    from heli_cli.sinks.run_folder import OVERRIDES_SNAPSHOT, load_yaml

    recorded = load_yaml(folder / OVERRIDES_SNAPSHOT)
    return [str(o) for o in recorded] if isinstance(recorded, list) else []


_COLUMNS = ("path", "sweep", "job", "status", "error", "message", "name", "tags", "notes", "host", "pid", "started",
            "heartbeat", "beat_every", "finished", "wall_time_s", "config_hash", "overrides", "marker", "mtime_ns",
            "size")


class _Keys:
    """The index's key -> column map, read at the start of a write and grown as new keys come (a new pair of
    columns each: ``ALTER TABLE``, inside the writer's transaction)."""

    def __init__(self, db: sqlite3.Connection):
        self.db = db
        self.cols = {key: (col, kind) for key, col, kind in db.execute("SELECT key, col, kind FROM keys")}
        self.filled = {key for (key,) in db.execute("SELECT key FROM keys WHERE filled = 1")}

    def lacking(self, present) -> None:
        """A row without these overridden keys came: their effective values are to be looked up again."""
        for key in [k for k in self.filled if k not in present]:
            self.db.execute("UPDATE keys SET filled = 0 WHERE key = ?", (key,))
            self.filled.discard(key)

    def col(self, key: str, kind: str) -> str:
        found = self.cols.get(key)
        if found is None:
            col = f"k{len(self.cols)}"
            self.db.execute("INSERT INTO keys (key, col, kind) VALUES (?, ?, ?)", (key, col, kind))
            self.db.execute(f"ALTER TABLE runs ADD COLUMN {col}_n REAL")
            self.db.execute(f"ALTER TABLE runs ADD COLUMN {col}_t TEXT")
            found = self.cols[key] = (col, kind)
        elif kind == "override" and found[1] != "override":  # a key some job overrides: its others get effective values
            self.db.execute("UPDATE keys SET kind = 'override', filled = 0 WHERE key = ?", (key,))
            found = self.cols[key] = (found[0], "override")
            self.filled.discard(key)
        return found[0]


def _store(db: sqlite3.Connection, row: dict, vals: list, keys: _Keys | None = None) -> None:
    """The row of one job folder, replacing the one it had (inside the caller's transaction)."""
    keys = _Keys(db) if keys is None else keys
    names, values = list(_COLUMNS), [row[c] for c in _COLUMNS]
    for key, kind, num, text in vals:
        col = keys.col(key, kind)
        names += [f"{col}_n", f"{col}_t"]
        values += [num, None if kind == "metric" and num is not None else text]  # a metric's number is its text
    keys.lacking({v[0] for v in vals})
    db.execute("DELETE FROM runs WHERE path = ?", (row["path"],))
    db.execute(f"INSERT INTO runs ({', '.join(names)}) VALUES ({', '.join('?' * len(names))})", values)


# --- feeding ----------------------------------------------------------------------------------------

_connections: dict[tuple[str, int], sqlite3.Connection] = {}
_reported = False


def record_finished(run_dir: Path, payload: dict, file: Path | None = None) -> None:
    """Add the job whose metrics.json (``payload``) was just written to its results root's index ``file``
    (default: that of its results root, ``index_place.results_root``), if that index exists; on a network
    filesystem only readers write an index.
    Never raises: a failure is one line on stderr, once a process (the index is a cache; the next reader
    syncs it from the folders)."""
    global _reported
    try:
        if file is None:
            root = results_root(run_dir)
            file = None if root is None else root / INDEX_NAME
        if file is None or not file.is_file() or file.is_symlink() or on_network_fs(file.parent):
            return
        key = (str(file), os.getpid())
        db = _connections.get(key)
        if db is None:
            db = _connections[key] = connect(file)
        row, vals = folder_row(run_dir, payload, marker(Path(os.path.realpath(run_dir))))  # as a rebuild reads it
        db.execute("BEGIN IMMEDIATE")
        try:
            _store(db, row, vals)
            db.execute("COMMIT")
        except BaseException:
            db.execute("ROLLBACK")
            raise
    except Exception as exc:  # noqa: BLE001  the run's status is its folder's, never the index's
        if not _reported:
            _reported = True
            print(f"heli: run index not updated ({type(exc).__name__}: {exc}); heli runs --reindex rebuilds it",
                  file=sys.stderr)


def job_folders(root: Path) -> list[Path]:
    """Every job folder under ``root`` (real paths), as ``tables.collect.find_jobs`` finds them."""
    from heli_cli.tables.collect import find_jobs

    return [Path(os.path.realpath(j.path)) for j in find_jobs([root], expected=False)]


@dataclass(frozen=True)
class SyncReport:
    added: int
    changed: int
    removed: int


def sync(db: sqlite3.Connection, root: Path) -> SyncReport:
    """Bring the index up to date with the job folders under ``root``: read a folder only when it is new or its
    marker file changed (size, mtime); drop the rows of folders that are gone."""
    root_real = os.path.realpath(root)
    known = {path: (name, mtime, size) for path, name, mtime, size in
             db.execute("SELECT path, marker, mtime_ns, size FROM runs WHERE path = ? OR path LIKE ? ESCAPE '\\'",
                        (root_real, _like_prefix(root_real)))}
    added = changed = 0
    db.execute("BEGIN IMMEDIATE")
    try:
        keys = _Keys(db)
        seen = set()
        for folder in job_folders(root):
            path = str(folder)
            seen.add(path)
            mark = marker(folder)
            before = known.get(path)
            if before == (mark.name, mark.mtime_ns, mark.size):  # a heartbeat changes status.json's mtime too
                continue
            _store(db, *folder_row(folder, mark=mark), keys)
            added, changed = (added + 1, changed) if before is None else (added, changed + 1)
        gone = [p for p in known if p not in seen]
        db.executemany("DELETE FROM runs WHERE path = ?", [(p,) for p in gone])
        db.execute("COMMIT")
    except BaseException:
        db.execute("ROLLBACK")
        raise
    return SyncReport(added, changed, len(gone))


def rebuild(db: sqlite3.Connection, root: Path) -> SyncReport:
    """The index of ``root`` afresh from its folders."""
    root_real = os.path.realpath(root)
    db.execute("DELETE FROM runs WHERE path = ? OR path LIKE ? ESCAPE '\\'", (root_real, _like_prefix(root_real)))
    return sync(db, root)


def _like_prefix(path: str) -> str:
    escaped = path.rstrip("/").replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
    return escaped + "/%"


def open_synced(root: Path, reindex: bool = False) -> sqlite3.Connection:
    """The index of ``root`` (its file, or in memory outside the working directory), synced with the folders."""
    db = connect(index_file(root), fresh=reindex)
    try:
        (rebuild if reindex else sync)(db, root)
    except sqlite3.Error as exc:
        db.close()
        raise IndexError_(f"run index: {exc}") from None
    return db


# --- querying ---------------------------------------------------------------------------------------

def keys(db: sqlite3.Connection) -> list[str]:
    """Every column a query may name: the fixed ones, then every key of the index."""
    found = [k for (k,) in db.execute("SELECT key FROM keys ORDER BY key")]
    return [*FIXED, *(k for k in found if k not in FIXED)]


def present(db: sqlite3.Connection, wanted) -> list[str]:
    """The keys of ``wanted`` a query may name in this index (fixed columns, keys some row has)."""
    cols = _Keys(db).cols
    return [k for k in wanted if k in FIXED or k in cols]


def _column(db: sqlite3.Connection, key: str, option: str) -> tuple[str, str] | None:
    """(the SQL column prefix heli made for ``key``, its kind); None for a fixed column; QueryError for a key
    the index does not have."""
    from heli_cli.tables.conditions import QueryError

    if key in FIXED:
        return None
    found = db.execute("SELECT col, kind FROM keys WHERE key = ?", (key,)).fetchone()
    if found is None:
        raise QueryError(option, f"unknown column {key!r}; columns: {', '.join(keys(db))}")
    return found


def _fill_effective(db: sqlite3.Connection, key: str) -> None:
    """For a key some job overrides: the value every other job used (its snapshot), stored in its row."""
    found = db.execute("SELECT col, kind, filled FROM keys WHERE key = ?", (key,)).fetchone()
    if found is None or found[1] != "override" or found[2]:
        return
    col = found[0]
    from heli_cli.tables.collect import effective_value

    cache: dict = {}
    db.execute("BEGIN IMMEDIATE")
    try:
        lacking = db.execute(f"SELECT id, path FROM runs WHERE {col}_t IS NULL").fetchall()
        rows = [(*_cell(effective_value(Path(path), key, cache)), run) for run, path in lacking]
        db.executemany(f"UPDATE runs SET {col}_n = ?, {col}_t = ? WHERE id = ?", rows)
        db.execute("UPDATE keys SET filled = 1 WHERE key = ?", (key,))
        db.execute("COMMIT")
    except BaseException:
        db.execute("ROLLBACK")
        raise


def _number(cond) -> float | None:
    try:
        value = float(cond.value)
    except ValueError:
        return None
    return value


def _condition_sql(db: sqlite3.Connection, cond) -> tuple[str, list]:
    """The SQL of one ``tables.query.Condition`` and its parameters (the column heli's, every value bound)."""
    from heli_cli.tables.conditions import QueryError

    found = _column(db, cond.column, "--where")
    op = _SQL_OPS[cond.op]
    number = _number(cond)
    numeric = number is not None and not math.isnan(number)
    if cond.op not in ("=", "!=") and not numeric:
        raise QueryError("--where", f"{cond}: {cond.op} compares numbers, {cond.value!r} is not a number")
    if cond.column == "tags":
        if cond.op not in ("=", "!="):
            raise QueryError("--where", f"{cond}: tags is a list; only = (one of them) and != (none of them) apply")
        sql = "instr(',' || coalesce(tags, '') || ',', ?) > 0"
        return (sql if cond.op == "=" else f"NOT ({sql})"), [f",{cond.value},"]
    if found is None:
        column = FIXED[cond.column]
        if cond.column == "status" and cond.value not in _LIVE:
            column = "status"  # a stored status other than running: the live one is the same; no call per row
        if cond.column in _TEXT_FIXED:
            if cond.op not in ("=", "!="):
                raise QueryError("--where", f"{cond}: {cond.column} is text; only = and != apply")
            value = cond.value
        else:
            value = number
    else:
        _fill_effective(db, cond.column)
        column, value = (f"{found[0]}_n", number) if numeric else (f"{found[0]}_t", cond.value)
    if op == "!=":
        return f"({column} IS NULL OR {column} != ?)", [value]
    return f"{column} {op} ?", [value]


@dataclass(frozen=True)
class Result:
    columns: list[str]
    rows: list[list]
    total: int  # rows matching before the limit


def query(db: sqlite3.Connection, conditions=(), sort=(), descending: bool = False, columns=(), limit: int = 0) -> Result:
    """Rows of the index meeting every condition, sorted (missing values last), the
    ``columns`` asked for (fixed columns or keys), at most ``limit`` rows (0: all).

    ``status`` is shown live: a ``running`` row whose heartbeat stopped reads ``stale`` (``status=running``
    finds the live ones, ``status=stale`` the stopped ones)."""
    from heli_cli.tables.conditions import Condition, parse_condition

    where, params = [], []
    for cond in conditions:
        cond = cond if isinstance(cond, Condition) else parse_condition(cond)
        sql, more = _condition_sql(db, cond)
        where.append(sql)
        params += more
    order = []
    direction = "DESC" if descending else "ASC"
    for key in sort:
        found = _column(db, key, "--sort")
        if found is None:
            order += [f"{FIXED[key]} IS NULL", f"{FIXED[key]} {direction}"]
        else:
            _fill_effective(db, key)
            col = found[0]
            order += [f"({col}_n IS NULL AND {col}_t IS NULL)", f"{col}_n {direction}", f"{col}_t {direction}"]
    order.append("id ASC")
    wanted = list(columns) or ["status", "name", "path"]
    selected = []
    for key in wanted:
        found = _column(db, key, "--columns")
        if found is None:
            selected.append(FIXED[key])
        else:
            _fill_effective(db, key)
            col, kind = found
            # a metric as its number (text when it has none); a config value as it was written
            selected.append(f"coalesce({col}_n, {col}_t)" if kind == "metric" else f"{col}_t")
    clause = f"WHERE {' AND '.join(where)}" if where else ""
    # the count of a filtered query in the same scan; of every row from the smallest index, so that the
    # first rows of a sort over all rows come from SQLite's top-N sort, not a sort of every row
    counted = "count(*) OVER ()" if where else "NULL"
    sql = (f"SELECT {counted}, {', '.join(selected)} FROM runs {clause} "
           f"ORDER BY {', '.join(order)}" + (" LIMIT ?" if limit else ""))
    rows, total = [], 0
    for found in db.execute(sql, [*params, *([limit] if limit else [])]):
        total = found[0]
        rows.append(list(found[1:]))
    if not where:
        total = db.execute("SELECT count(*) FROM runs").fetchone()[0]
    return Result(wanted, rows, total)


def _live_state_sql(host, pid, heartbeat, every) -> str:
    """A ``running`` row's status as shown: ``stale`` once its heartbeat stopped (``live_status.state``)."""
    if heartbeat is None:
        return live_status.RUNNING
    return live_status.state({"host": host, "pid": pid, "heartbeat": heartbeat, "every": every})


#: Stored statuses whose folders a prefilter always keeps: their table rows read the folder afresh.
_UNSETTLED = ("missing", live_status.RUNNING)


def narrow(jobs, roots, conditions) -> list:
    """The ``tables.collect.JobFolder``s of ``jobs`` that may meet ``conditions``, by the run indexes of ``roots``
    (each synced first): ``heli table --index`` then reads only those folders, and its own filter decides. A
    condition an index cannot answer (a column it does not have), a job without a folder, or one unfinished when
    it was indexed, is kept; an index that cannot be opened keeps every job."""
    from heli_cli.tables.conditions import Condition, QueryError, parse_condition

    parsed = [c if isinstance(c, Condition) else parse_condition(c) for c in conditions]
    keep: set[str] = set()
    for root in roots:
        root = Path(root)
        if not root.is_dir():
            continue
        try:
            db = open_synced(root)
        except IndexError_:
            return list(jobs)
        try:
            usable_conditions = []
            for cond in parsed:
                try:
                    _condition_sql(db, cond)
                    usable_conditions.append(cond)
                except QueryError:
                    continue
            found = query(db, usable_conditions, columns=["path"])
            keep.update(row[0] for row in found.rows)
            keep.update(p for (p,) in db.execute(
                f"SELECT path FROM runs WHERE status IN ({', '.join('?' * len(_UNSETTLED))})", _UNSETTLED))
        finally:
            db.close()
    return [j for j in jobs if j.problem is not None or not j.path.exists() or os.path.realpath(j.path) in keep]
