"""The runs and sweeps under a folder, newest first, for ``heli runs``.

Reads only ``metrics.json`` and ``multirun.yaml`` (no pandas): a sweep is one
entry with its jobs' status counts (``3 ok, 1 error, 1 missing``; every job the
sweep was launched with counts, a job without a folder as ``missing``), a run is
one entry with its headline metrics and, when it has them, its name and tags
(``config/identity.py``: the ``name`` column, ``baseline [paper,case2]``). A damaged
``metrics.json`` is ``corrupt``; so is a sweep whose ``multirun.yaml`` cannot be read or
defines more jobs than heli reads (``tables.expected``): ``corrupt (<why>); 2 ok``, its
jobs counted from the folders found. A job folder without ``metrics.json`` whose
``status.json`` says it runs is ``running``, or ``stale`` once its heartbeat stopped
(``heli_cli.sinks.live_status``): ``4 ok, 2 running``.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from heli_cli.config.identity import KEYS as LABEL_KEYS
from heli_cli.metrics.labels import HEADLINE as HEADLINE_METRICS
from heli_cli.metrics.labels import LABELS
from heli_cli.overrides import key_of, label
from heli_cli.sinks import live_status
from heli_cli.sinks.run_folder import (CORRUPT, MISSING, is_job, is_sweep, job_number, read_metrics, read_overrides,
                                       sweep_task_overrides, usable)

#: (metric, header, format): the headline metrics (``heli_cli.metrics.labels``), pitch/yaw.
HEADLINE = tuple((name, LABELS[name].short_header, LABELS[name].narrow_fmt) for name in HEADLINE_METRICS)
HEADERS = ("time", "kind", "status", "overrides", *(h for _, h, _ in HEADLINE), "path")
#: the folder's ``<date>/<time>[-<micro>][-<name>]``
_STAMP = re.compile(r"(\d{4}-\d{2}-\d{2})[/\\](\d{2}-\d{2}-\d{2})(?:-(\d{1,6}))?(?:-[A-Za-z0-9_+][A-Za-z0-9_.+-]*)?$")


@dataclass
class Entry:
    kind: str  # "run" or "sweep"
    path: Path
    time: datetime
    status: str
    overrides: list[str] = field(default_factory=list)
    metrics: dict = field(default_factory=dict)
    name: str | None = None
    tags: tuple[str, ...] = ()
    notes: str | None = None

    @property
    def labelled(self) -> bool:
        return bool(self.name or self.tags)

    def label_cell(self) -> str:
        """``baseline [paper,case2]``: the name, then the tags."""
        tags = f"[{','.join(self.tags)}]" if self.tags else ""
        return " ".join(p for p in (self.name or "", tags) if p)

    def cells(self, labels: bool = False, notes: bool = False) -> list[str]:
        """The row of ``headers(labels, notes)``; ``labels``: with the ``name`` column (and without those
        overrides); ``notes``: with the ``notes`` column."""
        pairs = []
        for key, _, fmt in HEADLINE:
            values = [self.metrics.get(f"{key}_{i}") for i in (1, 2)]
            pairs.append("" if all(_absent(v) for v in values) else
                         "/".join(_shown(v, fmt) for v in values))
        overrides = [o for o in self.overrides if not (labels and self.kind == "run" and key_of(o) in LABEL_KEYS)]
        shown = label(overrides) if overrides else ""
        front = [self.time.strftime("%Y-%m-%d %H:%M:%S"), self.kind, self.status]
        return [*front, *([self.label_cell()] if labels else []), shown, *pairs,
                *([self.notes or ""] if notes else []), str(self.path)]


def headers(labels: bool = False, notes: bool = False) -> tuple[str, ...]:
    """The listing's column headers; ``labels``: with the ``name`` column (some entry has a name or tags);
    ``notes``: with the ``notes`` column before ``path`` (some entry has notes)."""
    front = (*HEADERS[:3], "name", *HEADERS[3:-1]) if labels else HEADERS[:-1]
    return (*front, *(("notes",) if notes else ()), "path")


def folder_time(folder: Path) -> datetime:
    """The time in a ``<date>/<time>`` folder name, else the folder's modification time."""
    m = _STAMP.search(folder.as_posix())
    if m:
        micro = (m.group(3) or "0").ljust(6, "0")
        try:
            return datetime.strptime(f"{m.group(1)} {m.group(2)} {micro}", "%Y-%m-%d %H-%M-%S %f")
        except ValueError:
            pass
    return datetime.fromtimestamp(folder.stat().st_mtime)


def _absent(value) -> bool:
    return value is None or (isinstance(value, float) and math.isnan(value))


def _shown(value, fmt: str) -> str:
    if _absent(value):
        return "-"
    return fmt.format(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else str(value)


def job_status(folder: Path, payload: dict | None = None) -> str:
    """A job folder's status: its metrics.json's, else ``running`` or ``stale`` from its status.json, else
    ``missing``."""
    payload = read_metrics(folder) if payload is None else payload
    if payload["status"] == MISSING:
        live = live_status.read_status(folder)
        if live is not None:
            return live_status.state(live)
    return payload["status"]


def _run_entry(folder: Path) -> Entry:
    payload = read_metrics(folder)
    if not usable(payload):
        return Entry("run", folder, folder_time(folder), job_status(folder, payload), read_overrides(folder, None))
    name = payload.get("name") if isinstance(payload.get("name"), str) else None
    tags = payload.get("tags") if isinstance(payload.get("tags"), list) else []
    notes = payload.get("notes") if isinstance(payload.get("notes"), str) and payload.get("notes") else None
    return Entry("run", folder, folder_time(folder), payload["status"], list(payload.get("overrides") or []),
                 dict(payload.get("metrics") or {}), name, tuple(str(t) for t in tags), notes)


def status_counts(counts: dict[str, int]) -> str:
    """``{"ok": 5, "error": 1}`` -> ``5 ok, 1 error`` (most frequent first)."""
    ordered = sorted(counts.items(), key=lambda item: -item[1])
    return ", ".join(f"{n} {status}" for status, n in ordered) or "no jobs"


def _sweep_entry(folder: Path) -> Entry:
    from heli_cli.tables.expected import read_definition

    counts: dict[str, int] = {}
    numbers = set()
    for child in sorted(folder.iterdir(), key=lambda p: (job_number(p) or 0, p.name)):
        if child.is_dir() and not child.name.startswith(".") and is_job(child):
            status = job_status(child)
            counts[status] = counts.get(status, 0) + 1
            numbers.add(job_number(child))
    definition = read_definition(folder)
    never = [job for job in definition.jobs or [] if job.num not in numbers]
    if never:
        counts[MISSING] = counts.get(MISSING, 0) + len(never)
    status = status_counts(counts)
    if definition.problem is not None:
        status = f"{CORRUPT} ({definition.problem}); {status}"
    overrides = sweep_task_overrides(folder)
    names = [o.split("=", 1)[1] for o in overrides if key_of(o) == "name" and "=" in o]
    name = names[-1] if names and "," not in names[-1] else None  # one name for the whole sweep
    return Entry("sweep", folder, folder_time(folder), status, overrides, name=name)


def list_entries(root: Path) -> list[Entry]:
    """Every run and sweep under ``root``, newest first."""
    entries: list[Entry] = []
    for here, dirs, _ in os.walk(root):
        folder = Path(here)
        if is_sweep(folder):
            entries.append(_sweep_entry(folder))
            dirs[:] = []
        elif is_job(folder):
            entries.append(_run_entry(folder))
            dirs[:] = []
        else:
            dirs[:] = [d for d in dirs if not d.startswith(".")]
    return sorted(entries, key=lambda e: e.time, reverse=True)
