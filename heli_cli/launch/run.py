"""``heli run`` below the command line: check the arguments, then one run or a sweep.

Everything is checked before anything is made (``prepare``): every job of a
sweep, the Hydra settings and the target folder. The command line (``cli/app.py``)
only prints what comes back and picks the exit code.
"""

from __future__ import annotations

import argparse

from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path

from heli_cli.overrides import MAX_JOBS


@dataclass(frozen=True)
class RunRequest:
    """One ``heli run`` command line, read once: the argument list for Hydra and what the run path asks of it.

    Made by ``parse`` at the top of ``heli run`` (``cli/app.py``) and handed down:
    nothing below splits the same list again. A changed list (a resume's recorded
    overrides, a glob written out, the folder fixed) is a new request (``parse``).
    """

    args: tuple[str, ...]  #: the whole list, in order, a case choice quoted (``overrides.quote_case``)
    overrides: tuple[str, ...]  #: the overrides alone (``key=value``, ``group=option``), in order
    flags: dict = field(default_factory=dict)  #: Hydra's value flags (``--config-dir DIR``, ...) and their values
    prints: bool = False  #: ``--cfg``, ``--help``, ``--info``, ``-sc``: Hydra prints and runs no job

    @classmethod
    def parse(cls, args) -> RunRequest:
        from heli_cli.overrides import quote_case, split_args

        quoted = quote_case(list(args))
        overrides, flags, prints = split_args(quoted)
        return cls(tuple(quoted), tuple(overrides), flags, prints)

    @cached_property
    def hydra_args(self):
        """Hydra's parse of the list (its ``argparse`` namespace, ``overrides.parse_hydra_args``), made once; raises
        KeyedError naming a flag Hydra does not know or one without its value."""
        from heli_cli.config.hydra_args import args_parser
        from heli_cli.overrides import parse_hydra_args

        return parse_hydra_args(list(self.args), args_parser())

    @property
    def split(self) -> tuple:
        """``overrides.split_args`` of the list, as read: (overrides, flags, prints)."""
        return list(self.overrides), self.flags, self.prints

    @property
    def multirun(self) -> bool:
        from heli_cli.launch.sweep import MULTIRUN_FLAGS

        return any(a in MULTIRUN_FLAGS for a in self.args)

    @property
    def search(self) -> str | None:
        """The search sweeper the command line chooses (``hydra/sweeper=optuna``), or None."""
        from heli_cli.overrides import search_sweeper

        return search_sweeper(list(self.overrides))

    @property
    def may_record(self) -> bool:
        """Whether one run of it may write a recording: not when it switches it off (``rerun.enabled=false``) or
        only prints. Read off the text before anything is composed, to start the worker that imports rerun ahead
        (``sinks/recording_worker.py``); the composed config decides, and a worker started for a run that records
        nothing is killed at its end."""
        from heli_cli.overrides import key_of, unquote, value_of

        off = {"false", "off", "no", "n", "0"}  # what OmegaConf reads as False for a bool
        return not self.prints and not any(key_of(o) == "rerun.enabled" and unquote(value_of(o) or "").lower() in off
                                           for o in self.overrides)

    @property
    def may_batch(self) -> bool:
        """Whether a sweep of it may run on the batched launcher: not when it chooses another launcher
        (``hydra/launcher=...``) or only prints. Read off the text, before anything is composed; the composed
        config decides (workers forked for a sweep that does not use them are killed at its end)."""
        from heli_cli.overrides import key_of, unquote, value_of

        return not self.prints and all(unquote(value_of(o) or "") == "batched" for o in self.overrides
                                       if key_of(o).lstrip("+~") == "hydra/launcher")

    @property
    def expected_jobs(self) -> int | None:
        """How many jobs its sweep makes, counted without making them (``launch.sweep.count_expected``)."""
        from heli_cli.launch.sweep import count_expected

        return count_expected(list(self.overrides))

    def with_folder(self, key: str, root: Path) -> tuple[RunRequest, Path]:
        """The request with an explicit, absolute ``key`` (``hydra.sweep.dir`` or ``hydra.run.dir``), and that
        folder (``launch.sweep.with_folder``)."""
        from heli_cli.launch.sweep import with_folder
        from heli_cli.overrides import key_of, unquote, value_of

        given = [o for o in self.overrides if key_of(o) == key]
        folder = Path(unquote(value_of(given[-1]) or "")) if given else None
        if len(given) == 1 and folder.is_absolute() and folder == folder.expanduser():  # fixed already
            return self, folder
        args, folder = with_folder(list(self.args), key, root, overrides=list(self.overrides))
        kept = tuple(o for o in self.overrides if key_of(o) != key)  # what with_folder keeps, then its own override
        request = replace(self, args=tuple(args), overrides=(*kept, args[-1]))
        if "hydra_args" in vars(self):  # parsed already: the same flags, and these overrides in their order
            parsed = {**vars(self.hydra_args), "overrides": list(request.overrides)}
            vars(request)["hydra_args"] = argparse.Namespace(**parsed)
        return request, folder

    def with_args(self, args) -> RunRequest:
        """This request, or a new one for a changed argument list."""
        return self if tuple(args) == self.args else RunRequest.parse(args)


def may_record(args: list[str]) -> bool:
    """``RunRequest.may_record`` of an argument list."""
    return RunRequest.parse(args).may_record


def may_batch(args: list[str]) -> bool:
    """``RunRequest.may_batch`` of an argument list."""
    return RunRequest.parse(args).may_batch


@contextmanager
def sweep_start(request: RunRequest, resume: Path | None, single: bool):
    """A sweep's ``launch.checked_sweep.CheckedSweep`` (None for one run), with its worker processes
    (``launch.workers``) when the batched launcher may simulate its jobs (``RunRequest.may_batch``); the workers
    are killed on leaving.

    Entered at ``heli run``'s start: the workers are forked while this process has one thread.
    """
    if single:
        yield None
        return
    from heli_cli.launch.checked_sweep import CheckedSweep
    from heli_cli.launch.workers import SimWorkers, usable_cores

    # started first, before counting the jobs imports Hydra: the workers import the kernel meanwhile
    workers = SimWorkers.start(usable_cores()) if request.may_batch else None
    jobs = None if resume is not None else request.expected_jobs  # a resume's jobs are read later, from its folder
    if workers is not None and jobs is not None and jobs < 2:  # one simulation: no core to share
        workers.close()
        workers = None
    # a resume skips its finished jobs, and a search (hydra/sweeper=optuna) samples its jobs as it runs (the check
    # composes its bounds, no job of it): neither has a job to simulate ahead
    checked = CheckedSweep(workers, simulate=resume is None and request.search is None)
    try:
        yield checked
    finally:
        checked.close()
        if workers is not None:
            workers.close()


def prepare(request, resume: Path | None = None, checked=None, max_jobs: int = MAX_JOBS) -> RunRequest:
    """The request of ``heli run ARGS`` (a ``RunRequest`` or its argument list; or of ``--resume SWEEP_DIR``) for
    Hydra, every job checked.

    ``checked``: a sweep's ``launch.checked_sweep.CheckedSweep``, given each job as the check passes it;
    ``max_jobs``: the most jobs a sweep may have. A sweep's ``glob(...)`` comes back
    as the options it selects. Raises KeyedError (bad value, bad Hydra setting, a
    sweep too large) or ResumeError.
    """
    from heli_cli.config.compose import check_allowed, check_overrides
    from heli_cli.config.same_jobs import SameJobs
    from heli_cli.launch import sweep
    from heli_cli.launch.resume import resume_args

    if not isinstance(request, RunRequest):
        request = RunRequest.parse(request)
    if resume is not None:
        request = RunRequest.parse(resume_args(resume, [a for a in request.args if a not in sweep.MULTIRUN_FLAGS]))
    if request.prints:  # --cfg, --help, ...: Hydra prints and runs nothing, so nothing to check
        return request
    from heli_cli.sinks.live_status import check_setting

    check_setting()  # HELI_HEARTBEAT_S, which every job of the run reads
    if request.multirun:
        from heli_cli.launch.task import MULTIRUN_MODE

        # every combination and the Hydra settings, before any folder is made or any job starts
        same = SameJobs(request.search, then=None if checked is None else checked.checked)  # two jobs of one config
        # composed as the launch composes them (its folder, job count and mode), for the launcher to take as they are
        request, _ = sweep.launch_request(request)
        args = check_overrides(list(request.args), on_job=same.checked, max_jobs=max_jobs,
                               split=request.split, launch_tail=(MULTIRUN_MODE,),
                               keep=None if checked is None else checked.keep)
        same.warn()
        return request.with_args(args)
    # the guard on the overrides; a single run is composed and checked once, by run_single
    check_allowed(list(request.args), split=request.split, parsed=request.hydra_args)
    return request


@dataclass
class RunOutcome:
    run_dir: Path
    result: dict | None  #: ``task.run_job``'s ``{"status", "error", "run_dir"}``; None when no job ran


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM stopped one run; ``run_dir``: its folder, which holds what was written before (or does
    not exist: the signal came before it was made)."""

    def __init__(self, run_dir: Path):
        super().__init__(str(run_dir))
        self.run_dir = run_dir


def run_single(request: RunRequest) -> RunOutcome:
    """One run into a new (or empty) folder that this process holds while it writes.

    Raises KeyedError for a folder heli may not use or a composition error; a
    KeyboardInterrupt marks the job ``interrupted`` if its folder exists and is
    raised again as ``RunInterrupted``, as is an error that a signal left behind
    (``stopped_by_signal``).
    """
    from heli_cli.launch import sweep
    from heli_cli.launch.job import mark_interrupted
    from heli_cli.launch.task import SingleRun
    from heli_cli.sinks.folders import claim

    request, run_dir = request.with_folder("hydra.run.dir", sweep.RUN_ROOT)
    try:
        # composed, its Hydra node checked and its plan built: bad input stops here
        with SingleRun(list(request.args), parsed=request.hydra_args) as single:
            with claim(run_dir, "hydra.run.dir"):  # removed again only if this process made it and nothing was written
                try:
                    result = single.run()
                except KeyboardInterrupt:
                    try:
                        mark_interrupted(run_dir)
                    except OSError:  # a folder that takes no file (a full disk): the stop is read off the disk as it is
                        pass
                    raise
    except KeyboardInterrupt:
        raise RunInterrupted(run_dir) from None
    except Exception as exc:
        if stopped_by_signal(exc):
            raise RunInterrupted(run_dir) from exc
        raise
    return RunOutcome(run_dir, result)


def stopped_by_signal(exc: BaseException) -> bool:
    """Whether a KeyboardInterrupt is among the exceptions ``exc`` was raised from or while handling.

    A library's cleanup can turn the interrupt into an error of its own: Hydra's
    config reader closes a file it never opened (``UnboundLocalError``), and heli's
    composition reports that as a bad config. It is the stop, and is reported as one.
    """
    seen, todo = set(), [exc]
    while todo:
        current = todo.pop()
        if current is None or id(current) in seen:
            continue
        if isinstance(current, KeyboardInterrupt):
            return True
        seen.add(id(current))
        todo += [current.__cause__, current.__context__]
    return False


def run_print_request(request: RunRequest) -> None:
    """Let Hydra print (``--cfg job``, ``--help``, ...); a composition error is one ConfigError.

    The overrides are checked first, as for a run (Hydra itself would print a bad one over several lines).
    """
    from heli_cli.config.compose import check_overrides, one_line
    from heli_cli.errors import ConfigError
    from heli_cli.launch.task import launch

    if not {"-sc", "--shell-completion"} & set(request.args):  # its word (query=bash) is no override
        named = {k: request.flags[k] for k in ("--config-dir", "-cd", "--config-name", "-cn") if k in request.flags}
        check_overrides([*request.overrides, *(a for k, v in named.items() for a in (k, v))],
                        split=(list(request.overrides), named, False))
    try:
        launch(list(request.args))
    except ConfigError:
        raise
    except Exception as exc:  # Hydra's composition errors, as one line naming the key
        raise ConfigError("override", one_line(exc)) from exc
