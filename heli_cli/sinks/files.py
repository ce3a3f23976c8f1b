"""Atomic file writes: write to a temporary file beside the target, then rename."""

from __future__ import annotations

import json
import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def atomic_path(target: str | os.PathLike):
    """Yield a temporary path in the target's folder; rename it onto ``target`` on success."""
    target = Path(target)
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
    """Read a metrics.json; null metrics come back as NaN."""
    data = json.loads(Path(path).read_text())
    if isinstance(data.get("metrics"), dict):
        data["metrics"] = {k: (math.nan if v is None else v) for k, v in data["metrics"].items()}
    return data


def write_parquet(target, frame) -> None:
    with atomic_path(target) as tmp:
        frame.to_parquet(tmp, index=False)


def write_text(target, text: str) -> None:
    """A text file (Markdown, LaTeX), written atomically."""
    with atomic_path(target) as tmp:
        tmp.write_text(text)
