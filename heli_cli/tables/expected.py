"""The jobs a sweep was launched with, recomputed from the ``multirun.yaml`` in its folder.

Hydra's sweeper writes ``multirun.yaml`` before it starts any job, so a sweep
killed before Hydra set a job up, or one whose job folder was deleted, still
names every job: its overrides (the sweep's ``hydra.overrides.task`` split the
way ``BasicSweeper`` splits them; the job number is the position) and the folder
it gets (``hydra.sweep.subdir``, heli's ``<num>_<slug of override_dirname>``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from heli_cli.overrides import is_hydra_key, key_of, override_dirname, slug, split_jobs
from heli_cli.sinks.run_folder import read_sweep_record

#: The ``hydra.sweep.subdir`` of ``conf/config.yaml``; another subdir cannot be recomputed here.
HELI_SUBDIR = "${hydra.job.num}_${heli_slug:${hydra.job.override_dirname}}"


@dataclass(frozen=True)
class ExpectedJob:
    num: int
    overrides: tuple[str, ...]
    name: str  # the job folder's name inside the sweep folder


def sweep_jobs(sweep_dir: str | Path) -> list[ExpectedJob] | None:
    """Every job of the sweep in ``sweep_dir``, or None when that cannot be told.

    None for a sweep without a readable ``multirun.yaml``, another sweeper than
    Hydra's basic one or heli's (the basic one with a faster check), a ``hydra.sweep.subdir`` other than heli's, or overrides
    this parser cannot split (e.g. a glob, which needs the config search path).
    """
    try:
        hydra = read_sweep_record(Path(sweep_dir))
        sweeper = hydra.get("sweeper") or {}
        if str(sweeper.get("_target_", "")).rsplit(".", 1)[-1] not in ("BasicSweeper", "HeliSweeper") or (hydra.get("sweep") or {}).get("subdir") != HELI_SUBDIR:
            return None
        params = [f"{k}={v}" for k, v in (sweeper.get("params") or {}).items()]
        task = [str(o) for o in (hydra.get("overrides") or {}).get("task") or []]
        overrides = [o for o in params + task if not is_hydra_key(key_of(o, package=False))]
        jobs = split_jobs(overrides)
        naming = ((hydra.get("job") or {}).get("config") or {}).get("override_dirname") or {}
        kv_sep, item_sep = str(naming.get("kv_sep", "=")), str(naming.get("item_sep", ","))
        exclude = [str(k) for k in naming.get("exclude_keys") or []]
    except Exception:  # an unreadable or exotic multirun.yaml: the table lists the folders found
        return None
    return [ExpectedJob(num, tuple(job), f"{num}_{slug(override_dirname(job, kv_sep, item_sep, exclude))}")
            for num, job in enumerate(jobs)]
