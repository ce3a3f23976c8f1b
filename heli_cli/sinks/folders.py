"""Claim the folder a run or sweep writes into, before Hydra writes anything.

A claim makes sure heli writes only into a folder that is new or empty (or, when
resuming, the sweep being resumed), holds an exclusive lock on it for as long as
the process writes (``flock`` on the folder itself, so no lock file is left
behind; a second heli process on the same folder is refused at once), and
remembers which folders it created. ``release(discard_if_empty=True)`` removes
those, and only those, if nothing was written into them: heli never removes a
folder it did not create in this process, nor anything inside one.
"""

from __future__ import annotations

import fcntl
import os
from dataclasses import dataclass, field
from pathlib import Path

from heli_cli.errors import KeyedError


class FolderError(KeyedError):
    """The target folder cannot be used; ``key`` is the setting that named it."""


@dataclass
class FolderClaim:
    path: Path
    created: list[Path] = field(default_factory=list)  #: folders this process made, outermost first
    fd: int | None = None

    def release(self, discard_if_empty: bool = False) -> None:
        """Unlock; with ``discard_if_empty``, remove the folders this claim created if they are still empty."""
        if self.fd is not None:
            try:
                fcntl.flock(self.fd, fcntl.LOCK_UN)
            finally:
                os.close(self.fd)
                self.fd = None
        if discard_if_empty:
            _discard(self.created)
            self.created = []

    def __enter__(self) -> "FolderClaim":
        return self

    def __exit__(self, *exc) -> None:
        self.release(discard_if_empty=True)


def _discard(created: list[Path]) -> None:
    """Remove the folders this process made (innermost first), each only while empty."""
    for folder in reversed(created):
        try:
            folder.rmdir()  # only ever an empty folder
        except OSError:
            break


def _make(path: Path) -> list[Path]:
    """Create ``path`` and its missing parents; the ones created, outermost first.

    A path through ``..`` (``new/a/../../old``) may create folders that are not
    its parents; if a later step fails, the ones made so far are removed again.
    """
    missing = []
    for folder in [path, *path.parents]:
        if os.path.lexists(folder):
            break
        missing.append(folder)
    created = []
    for folder in reversed(missing):
        try:
            folder.mkdir()
        except FileExistsError:  # made meanwhile by someone else, or reached again through "..": not ours
            continue
        except OSError:
            _discard(created)
            raise
        created.append(folder)
    return created


def claim(path: str | os.PathLike, key: str, sweep_marker: str | None = None, resume: bool = False) -> FolderClaim:
    """Claim ``path`` (made absolute) for writing.

    The folder must be new or empty; when resuming it must hold ``sweep_marker``
    (the sweep being resumed). Raises FolderError naming ``key`` otherwise, or when
    another process holds the folder.
    """
    path = Path(path).expanduser().absolute()
    if os.path.lexists(path) and not path.is_dir():
        raise FolderError(key, f"{path} exists and is not a folder")
    try:
        created = _make(path)
    except OSError as exc:
        raise FolderError(key, f"cannot create {path}: {exc.strerror or exc}") from exc
    result = FolderClaim(path, created)
    try:
        result.fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
        fcntl.flock(result.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        result.release(discard_if_empty=True)
        raise FolderError(key, f"{path} is being written by another heli process; wait for it or choose another folder") from None
    except OSError as exc:
        result.release(discard_if_empty=True)
        raise FolderError(key, f"cannot open {path}: {exc.strerror or exc}") from exc
    entries = os.listdir(path)
    is_sweep = sweep_marker is not None and sweep_marker in entries
    if resume and not is_sweep:
        result.release(discard_if_empty=True)
        raise FolderError(key, f"{path} is not a sweep folder (no {sweep_marker})")
    if entries and not resume:
        result.release(discard_if_empty=True)  # the folder is not ours; the ones made on the way to it are
        shown = ", ".join(sorted(entries)[:3]) + (", ..." if len(entries) > 3 else "")
        hint = f"; to finish the sweep there: heli run --resume {path}" if is_sweep else ""
        raise FolderError(key, f"{path} is not empty ({shown}): heli writes only into a new or empty folder{hint}")
    return result
