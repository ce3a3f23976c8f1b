"""How far a sweep is, read off its folder: for ``heli watch``.

Every job the sweep was launched with (``tables.expected``; else the job folders found)
is ``done`` (a simulation result: ``ok``, ``diverged``, ``barrier_crossed``,
``solver_failed``), ``failed`` (``error``, ``interrupted``, ``corrupt``), ``running``,
``stale`` (its heartbeat stopped: ``sinks/live_status.py``) or ``missing`` (not started).
The rate is finished jobs per second since the sweep started (its ``multirun.yaml``'s
mtime); the time left is what is not finished at that rate. The best and worst rows
are the finished jobs with the smallest and largest value of one metric.

``SweepWatch`` reads a job's ``metrics.json`` once and again only when its size or mtime
changed, so a watch of a long sweep reads each finished job once.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from heli_cli.sinks import live_status
from heli_cli.sinks.run_folder import METRICS, SWEEP_MARKER, is_job, job_number, read_metrics, usable

DONE, FAILED, MISSING = "done", "failed", "missing"
RESULTS = ("ok", "diverged", "barrier_crossed", "solver_failed")
KINDS = (DONE, live_status.RUNNING, live_status.STALE, FAILED, MISSING)


@dataclass(frozen=True)
class Row:
    job: int | None
    overrides: str
    value: float


@dataclass
class Progress:
    total: int
    counts: dict[str, int]
    elapsed_s: float
    best: list[Row] = field(default_factory=list)
    worst: list[Row] = field(default_factory=list)

    @property
    def finished(self) -> int:
        return self.counts[DONE] + self.counts[FAILED]

    @property
    def complete(self) -> bool:
        """Every job finished (none running, stale or missing)."""
        return self.total > 0 and self.finished == self.total

    @property
    def rate(self) -> float:
        """Finished jobs per second since the sweep started."""
        return self.finished / self.elapsed_s if self.elapsed_s > 0 else math.nan

    @property
    def time_left_s(self) -> float:
        left = self.total - self.finished
        if left == 0:
            return 0.0
        return left / self.rate if self.rate > 0 else math.nan


class SweepWatch:
    """The progress of the sweep in ``sweep_dir``, read again at every ``read``."""

    def __init__(self, sweep_dir: Path, metric: str, rows: int = 3):
        self.sweep_dir, self.metric, self.rows = Path(sweep_dir), metric, rows
        self._seen: dict[Path, tuple[int, int, str, float, str]] = {}

    def _expected(self) -> dict[Path, tuple[int | None, str]]:
        from heli_cli.overrides import label
        from heli_cli.tables.expected import read_definition

        jobs = {self.sweep_dir / job.name: (job.num, label(list(job.overrides))) for job in read_definition(self.sweep_dir).jobs or []}
        for child in sorted(self.sweep_dir.iterdir()):
            if child.is_dir() and not child.name.startswith(".") and child not in jobs and is_job(child):
                jobs[child] = (job_number(child), child.name.partition("_")[2])
        return jobs

    def _finished(self, folder: Path) -> tuple[str, float, str] | None:
        """(status, the metric's value, overrides) of a finished job, None when it has no metrics.json."""
        try:
            st = os.stat(folder / METRICS)
        except OSError:
            return None
        cached = self._seen.get(folder)
        if cached is not None and cached[:2] == (st.st_size, st.st_mtime_ns):
            return cached[2:]
        payload = read_metrics(folder)
        value = (payload.get("metrics") or {}).get(self.metric) if usable(payload) else None
        number = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan
        entry = (payload["status"], number)
        self._seen[folder] = (st.st_size, st.st_mtime_ns, *entry)
        return entry

    def read(self, now: float | None = None) -> Progress:
        now = time.time() if now is None else now
        counts = dict.fromkeys(KINDS, 0)
        values: list[Row] = []
        for folder, (num, overrides) in self._expected().items():
            finished = self._finished(folder)
            if finished is not None:
                status, value = finished
                counts[DONE if status in RESULTS else FAILED] += 1
                if status in RESULTS and not math.isnan(value):
                    values.append(Row(num, overrides, value))
                continue
            live = live_status.read_status(folder) if folder.is_dir() else None
            counts[live_status.state(live, now) if live is not None else MISSING] += 1
        try:
            started = os.stat(self.sweep_dir / SWEEP_MARKER).st_mtime
        except OSError:
            started = now
        values.sort(key=lambda r: (r.value, r.job if r.job is not None else -1))
        return Progress(sum(counts.values()), counts, max(now - started, 0.0), values[:self.rows],
                        values[::-1][:self.rows])
