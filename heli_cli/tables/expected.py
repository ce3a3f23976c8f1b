"""The jobs a sweep was launched with, recomputed from the ``multirun.yaml`` in its folder.

Hydra's sweeper writes ``multirun.yaml`` before it starts any job, so a sweep
killed before Hydra set a job up, or one whose job folder was deleted, still
names every job: its overrides (the sweep's ``hydra.overrides.task`` split the
way ``BasicSweeper`` splits them; the job number is the position) and the folder
it gets (``hydra.sweep.subdir``, heli's ``<num>_<slug of override_dirname>``).
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path

#: The ``hydra.sweep.subdir`` of ``conf/config.yaml``; another subdir cannot be recomputed here.
HELI_SUBDIR = "${hydra.job.num}_${heli_slug:${hydra.job.override_dirname}}"
MARKER = "multirun.yaml"


@dataclass(frozen=True)
class ExpectedJob:
    num: int
    overrides: tuple[str, ...]
    name: str  # the job folder's name inside the sweep folder


def slug(text: str, limit: int = 80) -> str:
    """A path-safe, readable folder name from Hydra's ``override_dirname``.

    ``controller/nominal=paper,initial.x1=[0.1,-0.2]`` -> ``controller-nominal=paper,initial.x1=0.1_-0.2``:
    ``,`` stays the separator between overrides, inside ``[...]``/``{...}`` it becomes ``_``;
    quotes and brackets go, ``/``, spaces and anything else unsafe become ``-``. A name
    longer than ``limit`` is cut and ends in a hash of the whole text, so it stays distinct.
    """
    out, depth = [], 0
    for ch in text:
        if ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth = max(depth - 1, 0)
        elif ch in "'\"\\":
            continue
        elif ch == "," and depth:
            out.append("_")
        elif ch == ":" and depth:
            out.append("-")
        elif ch.isascii() and (ch.isalnum() or ch in "._=,+-"):
            out.append(ch)
        else:
            out.append("-")
    safe = re.sub(r"-{2,}", "-", "".join(out)).strip("-.") or "default"
    if len(safe) > limit:
        digest = hashlib.sha1(text.encode()).hexdigest()[:8]
        safe = safe[: limit - 9].rstrip("-.") + "-" + digest
    return safe


def _load(path: Path) -> dict:
    import yaml

    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    with open(path) as fh:
        data = yaml.load(fh, Loader=loader)
    return data if isinstance(data, dict) else {}


def _key(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~").split("@", 1)[0]


def override_dirname(overrides, kv_sep: str = "=", item_sep: str = ",", exclude_keys=()) -> str:
    """Hydra's ``hydra.job.override_dirname`` (``config_loader_impl.get_overrides_dirname``)."""
    lines = sorted(o for o in overrides if _key(o) not in set(exclude_keys))
    return re.sub("[=]", kv_sep, item_sep.join(lines))


def sweep_jobs(sweep_dir: str | Path) -> list[ExpectedJob] | None:
    """Every job of the sweep in ``sweep_dir``, or None when that cannot be told.

    None for a sweep without a readable ``multirun.yaml``, another sweeper than
    Hydra's basic one or heli's (the basic one with a faster check), a ``hydra.sweep.subdir`` other than heli's, or overrides
    this parser cannot split (e.g. a glob, which needs the config search path).
    """
    try:
        hydra = _load(Path(sweep_dir) / MARKER).get("hydra") or {}
        sweeper = hydra.get("sweeper") or {}
        if str(sweeper.get("_target_", "")).rsplit(".", 1)[-1] not in ("BasicSweeper", "HeliSweeper") or (hydra.get("sweep") or {}).get("subdir") != HELI_SUBDIR:
            return None
        params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
        task = [str(o) for o in (hydra.get("overrides") or {}).get("task") or []]
        overrides = [o for o in params + task if not _key(o).startswith(("hydra.", "hydra/")) and _key(o) != "hydra"]
        from heli_cli.overrides import split_jobs

        jobs = split_jobs(overrides)
        naming = ((hydra.get("job") or {}).get("config") or {}).get("override_dirname") or {}
        kv_sep, item_sep = str(naming.get("kv_sep", "=")), str(naming.get("item_sep", ","))
        exclude = [str(k) for k in naming.get("exclude_keys") or []]
    except Exception:  # an unreadable or exotic multirun.yaml: the table lists the folders found
        return None
    return [ExpectedJob(num, tuple(job), f"{num}_{slug(override_dirname(job, kv_sep, item_sep, exclude))}")
            for num, job in enumerate(jobs)]
