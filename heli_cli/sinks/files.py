"""Files heli writes and reads back.

Writes are atomic: a temporary file beside the target, then a rename. A target is
a new path or an existing regular file; a symlink is followed, so the rename
replaces the file it points to and the link stays (``output_target``). Anything
else (a folder, FIFO, device, socket) is refused before anything is written.

``read_payload`` reads a job's ``metrics.json`` for every reader (tables,
listings, plots, resume) and never raises on bad content: a damaged file is a
payload with status ``corrupt`` and the reason, an absent one status ``missing``.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

from heli_cli.errors import KeyedError

#: Statuses ``read_payload`` gives a job folder whose metrics.json it cannot use.
MISSING, CORRUPT = "missing", "corrupt"
_STATUS = re.compile(r"^[a-z][a-z_]*$")
_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def output_target(path: str | os.PathLike, key: str = "--out") -> Path:
    """The file a write to ``path`` will replace: ``path`` itself, or a symlink's final target.

    Allowed: an existing regular file, or a new path whose nearest existing
    ancestor folder is a folder (the missing folders are created when writing).
    Raises ``KeyedError(key, ...)`` for anything else (a folder, FIFO, device,
    socket, a symlink loop, a path under a file); checks only, writes nothing.
    """
    given = Path(path).expanduser()
    try:
        target = given.resolve()  # follows every symlink, also a dangling one's chain
    except (OSError, RuntimeError) as exc:  # Python 3.11 raises RuntimeError on a symlink loop
        raise KeyedError(key, f"{path}: cannot follow the path ({exc})") from None
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise KeyedError(key, f"{path}: {exc.strerror or exc}") from None
    if mode is not None:
        if stat.S_ISREG(mode):
            return target
        kind = next((name for test, name in _KINDS if test(mode)), "not a regular file")
        via = f" (a symlink to {target})" if given.is_symlink() else ""
        raise KeyedError(key, f"{path}{via} is {kind}; give a new file name or an existing regular file")
    for parent in target.parents:
        if parent.exists():
            if not parent.is_dir():
                raise KeyedError(key, f"{path}: {parent} is not a folder")
            break
    return target


@contextmanager
def atomic_path(target: str | os.PathLike, key: str = "output"):
    """Yield a temporary path beside ``output_target(target)``; rename it onto that file on success."""
    target = output_target(target, key)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file ordinary permissions
    try:
        yield Path(tmp)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _clean(value):
    """JSON has no NaN/inf: write them as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    return value


def write_json(target, payload: dict) -> None:
    with atomic_path(target) as tmp:
        tmp.write_text(json.dumps(_clean(payload), indent=2, sort_keys=False) + "\n")


def read_json(path) -> dict:
    """Read a metrics.json; null metrics come back as NaN. Raises on a damaged file (see ``read_payload``)."""
    data = json.loads(Path(path).read_text())
    if isinstance(data.get("metrics"), dict):
        data["metrics"] = {k: (math.nan if v is None else v) for k, v in data["metrics"].items()}
    return data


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


def read_payload(path: str | os.PathLike) -> dict:
    """A job's ``metrics.json`` as a checked payload; never raises on what the file holds.

    Returns the payload (null metrics as NaN) if it has the shape heli writes
    (``payload_problem``); else ``{"status": "corrupt", "error": "metrics.json: <why>"}``;
    if there is no such file, ``{"status": "missing", "error": ...}``. Only a regular
    file is opened (a FIFO named metrics.json would block a reader forever).
    """
    path = Path(path)
    name = path.name
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        return {"status": MISSING, "error": f"no {name}: the job did not finish (or never started)"}
    except OSError as exc:
        return {"status": CORRUPT, "error": f"{name}: unreadable: {exc.strerror or exc}"}
    if not stat.S_ISREG(mode):
        return {"status": CORRUPT, "error": f"{name}: not a regular file"}
    try:
        data = json.loads(path.read_bytes())
    except OSError as exc:
        return {"status": CORRUPT, "error": f"{name}: unreadable: {exc.strerror or exc}"}
    except (ValueError, RecursionError) as exc:  # bad JSON, bad UTF-8, absurd nesting
        reason = "empty" if not path.stat().st_size else f"not valid JSON ({str(exc).splitlines()[0][:120]})"
        return {"status": CORRUPT, "error": f"{name}: {reason}"}
    problem = payload_problem(data)
    if problem is not None:
        return {"status": CORRUPT, "error": f"{name}: {problem}"}
    if isinstance(data.get("metrics"), dict):
        data["metrics"] = {k: (math.nan if v is None else v) for k, v in data["metrics"].items()}
    return data


def write_parquet(target, frame) -> None:
    """A pandas DataFrame (without its index) or a pyarrow Table as Parquet, written atomically."""
    with atomic_path(target) as tmp:
        if hasattr(frame, "to_parquet"):
            frame.to_parquet(tmp, index=False)
        else:
            import pyarrow.parquet as pq

            pq.write_table(frame, tmp)


def write_text(target, text: str) -> None:
    """A text file (Markdown, LaTeX), written atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(text)
