"""The jobs a sweep was launched with, recomputed from the ``multirun.yaml`` in its folder.

Hydra's sweeper writes ``multirun.yaml`` before it starts any job, so a sweep
killed before Hydra set a job up, or one whose job folder was deleted, still
names every job: its overrides (the sweep's ``hydra.overrides.task`` split the
way ``BasicSweeper`` splits them; the job number is the position) and the folder
it gets (``hydra.sweep.subdir``, heli's ``<num>_<slug of override_dirname>``).

A ``multirun.yaml`` that cannot be read (``sinks.run_folder.read_sweep_file``: not
a regular file, too large, not YAML, aliases that expand too far) or that defines
more than ``MAX_JOBS`` jobs is a *corrupt* definition, with its reason; one of
another sweeper or folder naming is one this module cannot tell, without a reason.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from heli_cli.overrides import count_jobs, is_hydra_key, key_of, override_dirname, slug, split_jobs
from heli_cli.sinks.run_folder import SWEEP_MARKER, read_sweep_file
from heli_cli.sinks.safe_read import Unreadable

#: The ``hydra.sweep.subdir`` of ``conf/config.yaml``; another subdir cannot be recomputed here.
HELI_SUBDIR = "${hydra.job.num}_${heli_slug:${hydra.job.override_dirname}}"
#: The most jobs a sweep's definition may name for its readers (each is a row of its table).
MAX_JOBS = 100_000


@dataclass(frozen=True)
class ExpectedJob:
    num: int
    overrides: tuple[str, ...]
    name: str  # the job folder's name inside the sweep folder


@dataclass(frozen=True)
class SweepDefinition:
    """What a sweep folder's ``multirun.yaml`` says of its jobs."""

    #: Every job, or None when that cannot be told (see ``problem``).
    jobs: list[ExpectedJob] | None
    #: Why the definition is corrupt (one line, ``multirun.yaml: <why>``), None when it was read.
    problem: str | None = None


def read_definition(sweep_dir: str | Path) -> SweepDefinition:
    """The jobs of the sweep in ``sweep_dir``.

    No jobs and no problem for a sweep without a ``multirun.yaml``, another sweeper
    than Hydra's basic one or heli's (the basic one with a faster check), a
    ``hydra.sweep.subdir`` other than heli's, or overrides this parser cannot split
    (e.g. a glob, which needs the config search path). No jobs and a problem for a
    corrupt ``multirun.yaml`` (see the module docstring).
    """
    try:
        hydra = read_sweep_file(Path(sweep_dir)).get("hydra")
    except FileNotFoundError:
        return SweepDefinition(None)
    except Unreadable as exc:
        return SweepDefinition(None, str(exc))
    if not isinstance(hydra, dict):
        return SweepDefinition(None, f"{SWEEP_MARKER}: no hydra node (not the YAML Hydra writes)")
    try:
        sweeper = hydra.get("sweeper") or {}
        if str(sweeper.get("_target_", "")).rsplit(".", 1)[-1] not in ("BasicSweeper", "HeliSweeper") or (hydra.get("sweep") or {}).get("subdir") != HELI_SUBDIR:
            return SweepDefinition(None)
        task = (hydra.get("overrides") or {}).get("task")
        if not isinstance(task, list):  # Hydra always writes it, [] for a sweep of no overrides
            return SweepDefinition(None, f"{SWEEP_MARKER}: has no hydra.overrides.task (cut short, or not Hydra's)")
        params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
        task = [str(o) for o in task]
        overrides = [o for o in params + task if not is_hydra_key(key_of(o, package=False))]
        count = count_jobs(overrides)
        if count > MAX_JOBS:
            return SweepDefinition(None, f"{SWEEP_MARKER}: defines {count} jobs, more than the {MAX_JOBS} heli reads of a sweep")
        jobs = split_jobs(overrides)
        naming = ((hydra.get("job") or {}).get("config") or {}).get("override_dirname") or {}
        kv_sep, item_sep = str(naming.get("kv_sep", "=")), str(naming.get("item_sep", ","))
        exclude = [str(k) for k in naming.get("exclude_keys") or []]
    except Exception:  # an exotic multirun.yaml: the table lists the folders found
        return SweepDefinition(None)
    return SweepDefinition([ExpectedJob(num, tuple(job), f"{num}_{slug(override_dirname(job, kv_sep, item_sep, exclude))}")
                            for num, job in enumerate(jobs)])


def sweep_jobs(sweep_dir: str | Path) -> list[ExpectedJob] | None:
    """Every job of the sweep in ``sweep_dir``, or None when that cannot be told (``read_definition``)."""
    return read_definition(sweep_dir).jobs
