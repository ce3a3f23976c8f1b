"""How heli writes a file: atomically, and only onto a path it may replace.

Writes are atomic: a temporary file beside the target, then a rename. A target is
a new path or an existing regular file; a symlink is followed, so the rename
replaces the file it points to and the link stays (``output_target``). Anything
else (a folder, FIFO, device, socket) is refused before anything is written.

What the files of a run folder are called, and how they are read back, is
``heli_cli.sinks.run_folder``.
"""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from contextlib import contextmanager
from pathlib import Path

from heli_cli.errors import KeyedError

#: What a path that is not a regular file is, for a one-line reason: (test of ``st_mode``, its name).
FILE_KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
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
        kind = next((name for test, name in FILE_KINDS if test(mode)), "not a regular file")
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


def write_parquet(target, frame, dictionary: bool = True) -> None:
    """A pandas DataFrame (without its index) or a pyarrow Table as Parquet, written atomically.

    ``dictionary=False``: no dictionary encoding, for columns of distinct floats (a time
    series), where trying it costs several times the write and makes the file larger.
    """
    with atomic_path(target) as tmp:
        if hasattr(frame, "to_parquet"):
            frame.to_parquet(tmp, index=False, use_dictionary=dictionary)
        else:
            import pyarrow.parquet as pq

            pq.write_table(frame, tmp, use_dictionary=dictionary)


def write_text(target, text: str) -> None:
    """A text file (Markdown, LaTeX), written atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(text)
