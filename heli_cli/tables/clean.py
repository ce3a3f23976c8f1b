"""``heli clean``: what to remove from finished runs under a folder, and removing it.

``plan_clean`` only reads and returns a ``CleanPlan``: the files (and the
emptied folders of pruned runs) that would go, with their sizes, and what was
left alone and why. ``apply`` removes them. The rules, so that clean never
removes what it should not:

- Only inside ``root``: folders are walked without following symlinks, a job
  folder whose real path is outside ``root`` is skipped, and a symlink is never
  followed nor removed (a ``recording.rrd`` that is a link is not heli's).
- Only finished jobs: a job folder whose ``metrics.json`` is a regular file with
  the shape heli writes (``read_payload``). A job without it is unfinished
  (running, killed) and a damaged one may not be heli's: both are left alone.
- Only heli's folders: a job folder whose ``metrics.json`` carries heli's mark,
  the config hash of its own ``.hydra/config.yaml`` (``heli_cli.tables.owned``);
  a ``metrics.json`` written by hand or by another program is left alone, and so
  is its folder.
- Only the files heli writes, by name (``heli_cli.sinks.run_folder``).
  ``failed=True`` prunes a job whose status is ``error`` or ``interrupted``: its
  files, its ``.hydra/`` snapshot and then the empty folders; a job folder that
  holds anything else is left whole.
- Never under a running heli: every folder a heli process locks while it writes
  (the run folder, or the sweep folder of a job; ``heli_cli.sinks.folders``) is
  locked by ``apply`` for as long as it removes, and a folder another process
  holds makes the whole clean refused (``CleanError``) before anything goes.

A sweep whose jobs were pruned gets its table (``metrics.parquet``,
``metrics.csv``) rebuilt from its job folders: the pruned jobs become
``missing`` rows, which ``heli run --resume`` runs again. Only a sweep heli
made (``owned.sweep_problem``): another's table is left as it is.
"""

from __future__ import annotations

import fcntl
import os
import stat
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from heli_cli.errors import KeyedError
from heli_cli.sinks import run_folder
from heli_cli.sinks.run_folder import CORRUPT, MISSING, read_payload
from heli_cli.tables.collect import find_jobs
from heli_cli.tables.owned import job_problem, sweep_problem

#: Statuses of a finished job that ``failed=True`` prunes (diverged, barrier_crossed, solver_failed are results).
PRUNED = ("error", "interrupted")


class CleanError(KeyedError):
    """PATH cannot be cleaned (missing, not a folder, or held by a running heli)."""


def total_size(removals) -> int:
    return sum(r.size for r in removals)


@dataclass(frozen=True)
class Removal:
    path: Path
    size: int  #: bytes
    why: str  #: "recording", "time series" or "failed run (error)"


@dataclass
class CleanPlan:
    root: Path
    files: list[Removal] = field(default_factory=list)
    #: Emptied folders of pruned runs, removed after their files (deepest first); only while empty.
    folders: list[Path] = field(default_factory=list)
    #: What was left alone and why (one line each).
    kept: list[str] = field(default_factory=list)
    #: Folders a running heli would lock: held while removing.
    locks: list[Path] = field(default_factory=list)
    #: Sweep folders whose table is rebuilt after pruning.
    sweeps: list[Path] = field(default_factory=list)

    @property
    def size(self) -> int:
        """Bytes the plan would free."""
        return total_size(self.files)


def _regular(path: Path) -> os.stat_result | None:
    """lstat of ``path`` if it is a regular file (not a symlink), else None."""
    try:
        st = os.lstat(path)
    except OSError:
        return None
    return st if stat.S_ISREG(st.st_mode) else None


def _inside(path: Path, root: Path) -> bool:
    real = Path(os.path.realpath(path))
    return real == root or root in real.parents


def _prunable(folder: Path) -> tuple[list[Path], str | None]:
    """The files of a failed job folder heli wrote, or why the folder is left whole."""
    files = []
    for name in sorted(os.listdir(folder)):
        entry = folder / name
        if name == run_folder.SNAPSHOT and entry.is_dir() and not entry.is_symlink():
            for inner in sorted(os.listdir(entry)):
                if inner not in run_folder.SNAPSHOT_FILES or _regular(entry / inner) is None:
                    return [], f"holds {run_folder.SNAPSHOT}/{inner}, which heli did not write"
                files.append(entry / inner)
        elif name in run_folder.JOB_FILES and _regular(entry) is not None:
            files.append(entry)
        else:
            return [], f"holds {name}, which heli did not write"
    return files, None


def _lock_folders(job, given: Path) -> list[Path]:
    """The folders a heli writing this job could hold: its sweep's, every folder from ``given`` down to the job's."""
    chain = [job.path, *(p for p in job.path.parents if p == given or given in p.parents)]
    return ([job.sweep] if job.sweep is not None else []) + chain[::-1]


def plan_clean(path, recordings: bool = False, timeseries: bool = False, failed: bool = False) -> CleanPlan:
    """What ``apply`` would remove under ``path``; reads only. Raises CleanError for a bad ``path``
    or a folder held by a running heli."""
    given = Path(path)
    if not given.exists():
        raise CleanError("PATH", f"{path}: no such folder")
    if not given.is_dir():
        raise CleanError("PATH", f"{path}: not a folder (give a run, sweep or outputs folder)")
    root = Path(os.path.realpath(given))
    jobs = find_jobs([given], expected=False)
    if not jobs:
        raise CleanError("PATH", f"no runs or sweeps under {path}")
    plan = CleanPlan(root)
    foreign_sweeps: dict = {}  #: sweep folder -> why it is not heli's (None: it is)
    checked: dict = {}  #: job folder -> why it is not heli's (None: it is), checked once
    wanted = ((recordings, (run_folder.RECORDING,), "recording"), (timeseries, run_folder.TIMESERIES_FILES, "time series"))
    for job in jobs:
        folder, listed = job.path, len(plan.files)
        if not _inside(folder, root):
            plan.kept.append(f"{folder}: outside {path} (through a symlink), left alone")
            continue
        metrics = folder / run_folder.METRICS
        payload = read_payload(metrics) if _regular(metrics) is not None else {"status": MISSING}
        status = payload["status"]
        if status == MISSING:
            plan.kept.append(f"{folder}: not finished (no {run_folder.METRICS} file), left alone")
            continue
        if status == CORRUPT:
            plan.kept.append(f"{folder}: {payload['error']}; left alone")
            continue
        if folder not in checked:  # sweep_problem may have checked it for an earlier job of its sweep
            checked[folder] = job_problem(folder, payload)
        problem = checked[folder]
        if problem is not None:
            plan.kept.append(f"{folder}: not a run folder heli wrote ({problem}); left alone")
            continue
        if failed and status in PRUNED:
            files, problem = _prunable(folder)
            if problem is not None:
                plan.kept.append(f"{folder}: failed run ({status}) kept: it {problem}")
                continue
            plan.files += [Removal(f, _regular(f).st_size, f"failed run ({status})") for f in files]
            snapshot = folder / run_folder.SNAPSHOT
            plan.folders += ([snapshot] if snapshot.is_dir() else []) + [folder]
            if job.sweep is not None and job.sweep not in plan.sweeps:
                if job.sweep not in foreign_sweeps:
                    foreign_sweeps[job.sweep] = sweep_problem(job.sweep, jobs, known=checked)
                    if foreign_sweeps[job.sweep] is not None:
                        plan.kept.append(f"{job.sweep}: its table is not rebuilt: {foreign_sweeps[job.sweep]}")
                if foreign_sweeps[job.sweep] is None:
                    plan.sweeps.append(job.sweep)
        else:
            for chosen, names, why in wanted:
                for name in names if chosen else ():
                    target = folder / name
                    st = _regular(target)
                    if st is not None:
                        plan.files.append(Removal(target, st.st_size, why))
                    elif os.path.lexists(target):
                        plan.kept.append(f"{target}: not a regular file (a symlink?), left alone")
        if len(plan.files) > listed:  # a job clean touches: refused if a running heli holds it
            plan.locks += [f for f in _lock_folders(job, given) if f not in plan.locks]
    with hold(plan.locks):  # refuse now, in a dry run too, if a running heli holds one of them
        pass
    return plan


@contextmanager
def hold(folders):
    """Lock every folder as heli's writers do (``flock`` on the folder); CleanError if one is held."""
    with ExitStack() as stack:
        for folder in dict.fromkeys(os.path.realpath(f) for f in folders):  # one lock per folder: a second would block
            try:
                fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
            except FileNotFoundError:
                continue
            stack.callback(os.close, fd)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise CleanError("PATH", f"{folder} is being written by a running heli process; nothing removed "
                                         "(wait for it, or clean a folder it does not hold)") from None
            stack.callback(fcntl.flock, fd, fcntl.LOCK_UN)
        yield


@dataclass
class CleanResult:
    removed: list[Removal] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    tables: list[Path] = field(default_factory=list)


def apply(plan: CleanPlan) -> CleanResult:
    """Remove what ``plan`` lists, holding the locks of its folders; each file checked again first.

    A file that changed since the plan (gone, no longer a regular file, moved out
    of ``root``) is skipped; a folder is removed only while empty.
    """
    from heli_cli.tables.sweep_table import write_sweep_table

    result = CleanResult()
    with hold(plan.locks):
        for item in plan.files:
            st = _regular(item.path)
            if st is None or not _inside(item.path.parent, plan.root):
                result.skipped.append(f"{item.path}: changed since it was listed, left alone")
                continue
            try:
                item.path.unlink()
            except OSError as exc:
                result.skipped.append(f"{item.path}: not removed: {exc.strerror or exc}")
                continue
            result.removed.append(Removal(item.path, st.st_size, item.why))
        for folder in plan.folders:
            try:
                folder.rmdir()  # only ever an empty folder
            except OSError as exc:
                result.skipped.append(f"{folder}: not removed: {exc.strerror or exc}")
        for sweep in plan.sweeps:
            try:
                write_sweep_table(sweep)
                result.tables.append(sweep)
            except (KeyedError, OSError) as exc:
                result.skipped.append(f"{sweep}: sweep table not rewritten: {exc}")
    return result


def human(size: int) -> str:
    """Bytes as a person reads them: ``3.8 MB`` (powers of 1000)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if size >= scale:
            return f"{size / scale:.1f} {unit}"
    return f"{size} B"
