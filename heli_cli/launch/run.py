"""``heli run`` below the command line: check the arguments, then one run or a sweep.

Everything is checked before anything is made (``prepare``): every job of a
sweep, the Hydra settings and the target folder. The command line (``cli/app.py``)
only prints what comes back and picks the exit code.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from heli_cli.overrides import MAX_JOBS


def may_record(args: list[str]) -> bool:
    """Whether one run of ``heli run ARGS`` may write a recording: not when its command line switches it off
    (``rerun.enabled=false``) or only prints (``--cfg``, ``--help``, ...).

    Read off the text before anything is composed, to start the worker that
    imports rerun ahead (``sinks/recording_worker.py``); the composed config
    decides, and a worker started for a run that records nothing is killed at its end.
    """
    from heli_cli.overrides import key_of, split_args, unquote, value_of

    overrides, _, prints = split_args(args)
    off = {"false", "off", "no", "n", "0"}  # what OmegaConf reads as False for a bool
    return not prints and not any(key_of(o) == "rerun.enabled" and unquote(value_of(o) or "").lower() in off
                                  for o in overrides)


@contextmanager
def sweep_ahead(args: list[str], resume: Path | None, single: bool):
    """A sweep's ``launch.ahead.Ahead`` (None for one run), with its worker processes (``launch.workers``) when
    the batched launcher may simulate its jobs (``may_batch``); the workers are killed on leaving.

    Entered at ``heli run``'s start: the workers are forked while this process has one thread.
    """
    if single:
        yield None
        return
    from heli_cli.launch.ahead import Ahead
    from heli_cli.launch.sweep import expected_jobs
    from heli_cli.overrides import search_sweeper, split_args
    from heli_cli.launch.workers import SimWorkers, usable_cores

    # started first, before counting the jobs imports Hydra: the workers import the kernel meanwhile
    workers = SimWorkers.start(usable_cores()) if may_batch(args) else None
    jobs = None if resume is not None else expected_jobs(args)  # a resume's jobs are read later, from its folder
    if workers is not None and jobs is not None and jobs < 2:  # one simulation: no core to share
        workers.close()
        workers = None
    # a resume skips its finished jobs, and a search (hydra/sweeper=optuna) samples its jobs as it runs (the check
    # composes its bounds, no job of it): neither has a job to simulate ahead
    ahead = Ahead(workers, simulate=resume is None and search_sweeper(split_args(args)[0]) is None)
    try:
        yield ahead
    finally:
        ahead.close()
        if workers is not None:
            workers.close()


def may_batch(args: list[str]) -> bool:
    """Whether a sweep of ``heli run ARGS`` may run on the batched launcher: not when its command line chooses
    another launcher (``hydra/launcher=...``) or only prints. Read off the text, before anything is composed;
    the composed config decides (workers forked for a sweep that does not use them are killed at its end)."""
    from heli_cli.overrides import key_of, split_args, unquote, value_of

    overrides, _, prints = split_args(args)
    return not prints and all(unquote(value_of(o) or "") == "batched" for o in overrides
                              if key_of(o).lstrip("+~") == "hydra/launcher")


def prepare(args: list[str], resume: Path | None = None, ahead=None, max_jobs: int = MAX_JOBS) -> list[str]:
    """The Hydra arguments of ``heli run ARGS`` (or of ``--resume SWEEP_DIR``), every job checked.

    ``ahead``: a sweep's ``launch.ahead.Ahead``, given each job as the check passes it;
    ``max_jobs``: the most jobs a sweep may have. A sweep's ``glob(...)`` comes back
    as the options it selects. Raises KeyedError (bad value, bad Hydra setting, a
    sweep too large) or ResumeError.
    """
    from heli_cli.config.compose import check_allowed, check_overrides
    from heli_cli.config.same_jobs import SameJobs
    from heli_cli.overrides import quote_case, split_args
    from heli_cli.launch import sweep
    from heli_cli.launch.resume import resume_args

    args = quote_case(list(args))
    if resume is not None:
        args = resume_args(resume, [a for a in args if a not in sweep.MULTIRUN_FLAGS])
    if split_args(args)[2]:  # --cfg, --help, ...: Hydra prints and runs nothing, so nothing to check
        return args
    if sweep.is_multirun(args):
        # every combination and the Hydra settings, before any folder is made or any job starts
        same = SameJobs(args, then=None if ahead is None else ahead.checked)  # two jobs of one config: named
        args = check_overrides(args, on_job=same.checked, max_jobs=max_jobs)
        same.warn()
    else:  # a single run is composed and checked once, by run_single (task.SingleRun), before its folder
        check_allowed(args)
    return args


def is_print_request(args: list[str]) -> bool:
    """``--cfg``, ``--help``, ``--info``, ``-sc``: Hydra prints and runs no job."""
    from heli_cli.overrides import split_args

    return split_args(args)[2]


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


def run_single(args: list[str]) -> RunOutcome:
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

    args, run_dir = sweep.with_run_dir(args)
    try:
        with SingleRun(args) as single:  # composed, its Hydra node checked and its plan built: bad input stops here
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


def run_print_request(args: list[str]) -> None:
    """Let Hydra print (``--cfg job``, ``--help``, ...); a composition error is one ConfigError.

    The overrides are checked first, as for a run (Hydra itself would print a bad one over several lines).
    """
    from heli_cli.config.compose import check_overrides, one_line
    from heli_cli.errors import ConfigError
    from heli_cli.launch.task import launch
    from heli_cli.overrides import split_args

    overrides, flags, _ = split_args(args)
    if not {"-sc", "--shell-completion"} & set(args):  # its word (query=bash) is no override
        check_overrides([*overrides, *(a for k in ("--config-dir", "-cd", "--config-name", "-cn") if k in flags
                                       for a in (k, flags[k]))])
    try:
        launch(args)
    except ConfigError:
        raise
    except Exception as exc:  # Hydra's composition errors, as one line naming the key
        raise ConfigError("override", one_line(exc)) from exc
