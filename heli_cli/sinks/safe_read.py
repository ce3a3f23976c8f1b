"""How heli reads a file it may not have written: only a regular file, only so many bytes, YAML of bounded size.

Every reader of a run or sweep folder opens its files here. A folder can hold
anything a user or another program put there: a FIFO (an ordinary ``open``
waits for a writer forever), a device, a file of gigabytes, a YAML alias bomb
(a few hundred bytes whose aliases expand to billions of nodes when walked).
So a file is opened without blocking, checked to be a regular file (a symlink
to one is read, as any reader would), and read only up to a limit of its kind;
a YAML text is refused when its nodes, aliases expanded, are more than
``YAML_NODES``. A refusal is ``Unreadable`` with a one-line reason; an absent
file is ``FileNotFoundError``, so a caller can tell "not there" from "bad".
"""

from __future__ import annotations

import os
import stat
from contextlib import contextmanager
from pathlib import Path

from heli_cli.sinks.files import FILE_KINDS

#: The most bytes a JSON record (metrics.json, mc_summary.json) may hold: heli writes a few kB.
JSON_BYTES = 1 << 20
#: The most bytes a YAML file (the ``.hydra/`` snapshot, multirun.yaml) may hold: heli and Hydra write a few kB.
YAML_BYTES = 1 << 20
#: The most nodes a YAML document may have, every alias expanded: heli's snapshots have a few hundred.
YAML_NODES = 10_000


class Unreadable(ValueError):
    """A file a reader refuses; ``str(exc)`` is one line: ``<file name>: <why>``."""


def _size(count: int) -> str:
    return f"{count / (1 << 20):.3g} MiB" if count >= 1 << 20 else f"{count} bytes"


def open_regular(path: Path, follow_symlinks: bool = True) -> tuple[int, os.stat_result]:
    """A read-only descriptor of ``path`` and its stat, after checking it is a regular file (the caller closes it).

    ``O_NONBLOCK``: opening a FIFO returns at once instead of waiting for a writer.
    ``follow_symlinks=False``: a symlink is refused (``O_NOFOLLOW``).
    """
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | (0 if follow_symlinks else os.O_NOFOLLOW)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise
    except OSError as exc:
        raise Unreadable(f"{path.name}: cannot open ({exc.strerror or exc})") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        kind = next((name for test, name in FILE_KINDS if test(info.st_mode)), "a special file")
        raise Unreadable(f"{path.name}: not a regular file ({kind})")
    os.set_blocking(fd, True)
    return fd, info


def read_bytes(path: str | os.PathLike, limit: int) -> bytes:
    """The bytes of the regular file ``path``; Unreadable beyond ``limit`` bytes, FileNotFoundError if absent."""
    path = Path(path)
    fd, info = open_regular(path)
    try:
        if info.st_size > limit:
            raise Unreadable(f"{path.name}: {_size(info.st_size)}, more than the {_size(limit)} heli reads")
        chunks, total = [], 0
        while total <= limit:  # the file may grow while it is read: read at most one byte past the limit
            chunk = os.read(fd, limit + 1 - total)
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
    except OSError as exc:
        raise Unreadable(f"{path.name}: unreadable ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if total > limit:
        raise Unreadable(f"{path.name}: more than the {_size(limit)} heli reads")
    return b"".join(chunks)


@contextmanager
def open_binary(path: str | os.PathLike):
    """The regular file ``path`` opened for reading in binary (for pyarrow, which reads what it needs of it)."""
    fd, _ = open_regular(Path(path))
    with os.fdopen(fd, "rb") as file:
        yield file


def read_text(path: str | os.PathLike, limit: int) -> str:
    """``read_bytes`` decoded as UTF-8; Unreadable if it is not UTF-8 text."""
    data = read_bytes(path, limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise Unreadable(f"{Path(path).name}: not UTF-8 text") from None


def yaml_nodes(text: str) -> int:
    """How many nodes the YAML ``text`` has, every alias counted as the nodes it stands for.

    Walks the parser's events (no document is built): an anchored node's size is
    kept, an alias adds it again. Raises ``yaml.YAMLError`` on text that is not YAML,
    ValueError on an alias to a node that is not complete yet (a recursive one).
    """
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    sizes: dict[str, int] = {}
    open_nodes: list[list] = []  # [anchor, nodes so far] of each collection being read
    total = 0

    def add(count: int) -> None:
        nonlocal total
        if open_nodes:
            open_nodes[-1][1] += count
        else:
            total += count

    for event in yaml.parse(text, Loader=loader):
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            open_nodes.append([event.anchor, 1])
        elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
            anchor, count = open_nodes.pop()
            if anchor is not None:
                sizes[anchor] = count
            add(count)
        elif isinstance(event, yaml.ScalarEvent):
            if event.anchor is not None:
                sizes[event.anchor] = 1
            add(1)
        elif isinstance(event, yaml.AliasEvent):
            if event.anchor not in sizes:
                raise ValueError(f"an alias to a node not complete where it is used (*{event.anchor})")
            add(sizes[event.anchor])
    return total


def read_yaml_text(path: str | os.PathLike, limit: int = YAML_BYTES, nodes: int = YAML_NODES) -> str:
    """The text of a YAML file, checked to be at most ``limit`` bytes and ``nodes`` nodes (aliases expanded).

    Unreadable for a file refused (with why), FileNotFoundError if absent.
    """
    import yaml

    name = Path(path).name
    text = read_text(path, limit)
    try:
        count = yaml_nodes(text)
    except yaml.YAMLError as exc:
        raise Unreadable(f"{name}: not valid YAML ({str(exc).splitlines()[0][:120]})") from None
    except ValueError as exc:
        raise Unreadable(f"{name}: {exc}") from None
    if count > nodes:
        raise Unreadable(f"{name}: {count} YAML nodes with its aliases expanded, more than the {nodes} heli reads")
    return text


def load_yaml(path: str | os.PathLike):
    """A YAML file as plain data (YAML 1.1 safe types), checked as ``read_yaml_text`` checks it."""
    import yaml

    text = read_yaml_text(path)
    try:
        return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError as exc:
        raise Unreadable(f"{Path(path).name}: not valid YAML ({str(exc).splitlines()[0][:120]})") from None
