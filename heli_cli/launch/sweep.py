"""A Hydra multirun from the CLI: launch, then always write the sweep table and count failures.

The sweep runs through Hydra itself (its sweeper and the chosen launcher plugin).
The CLI fixes ``hydra.sweep.dir`` before launching, so it knows where the jobs
are, and reads their results from the job folders afterwards: with the joblib or
submitit launchers the jobs run in other processes, and Hydra skips its
end-of-sweep callback when a job raised.

Failed means status ``error`` (the job raised) or a job that left no
``metrics.json``; ``diverged``, ``barrier_crossed`` and ``solver_failed`` are
results of the experiment, not failures.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

from heli_cli.launch import recordings

SWEEP_ROOT = Path("outputs") / "sweeps"
RUN_ROOT = Path("outputs") / "runs"
MULTIRUN_FLAGS = ("-m", "--multirun")


def with_folder(args: list[str], key: str, root: Path, overrides: list[str] | None = None) -> tuple[list[str], Path]:
    """The arguments with an explicit, absolute ``key`` (``hydra.sweep.dir`` or ``hydra.run.dir``) and that folder.

    A folder given by the user wins; otherwise it is ``<root>/<date>/<time with
    microseconds>`` (the pattern of ``conf/config.yaml``), followed by ``-<name>``
    when the command line names the run (``name=baseline``, one value: a sweep over
    names has them in its job folders). Absolute, because a worker
    process (joblib reuses its workers within one Python process, Slurm starts
    elsewhere) may not share the caller's working directory. ``overrides``: the
    overrides of ``args`` when the caller has them (``launch.run.RunRequest``).
    """
    from heli_cli.overrides import key_of, quote_value, split_args, unquote, value_of

    rest, folder = [], None
    for arg in args:
        if key_of(arg) == key:
            folder = Path(unquote(value_of(arg) or ""))
        else:
            rest.append(arg)
    if folder is None:
        now = datetime.now()
        names = overrides if overrides is not None else split_args(args)[0]
        folder = root / now.strftime("%Y-%m-%d") / (now.strftime("%H-%M-%S-%f") + _name_suffix(names))
    folder = folder.expanduser().absolute()
    return [*rest, f"{key}={quote_value(str(folder))}"], folder


def _name_suffix(overrides: list[str]) -> str:
    """``-baseline`` for overrides with ``name=baseline`` (checked: ``config.identity.SAFE``), else empty."""
    from heli_cli.config.identity import check_name
    from heli_cli.overrides import key_of, unquote, value_of

    names = [unquote(value_of(o) or "") for o in overrides if key_of(o) == "name" and not o.startswith("~")]
    if not names or "," in names[-1] or names[-1] in ("null", ""):
        return ""
    return "-" + check_name(names[-1])


def with_sweep_dir(args: list[str], root: Path = SWEEP_ROOT) -> tuple[list[str], Path]:
    return with_folder(args, "hydra.sweep.dir", root)


def with_run_dir(args: list[str], root: Path = RUN_ROOT) -> tuple[list[str], Path]:
    return with_folder(args, "hydra.run.dir", root)


def shown(path: Path) -> str:
    """``path`` relative to the working directory when it is inside it."""
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def count_expected(overrides: list[str]) -> int | None:
    """How many jobs the sweep makes of these overrides, counted without making them: the grid of the basic
    sweeper, or a search sweeper's trials (``overrides.search_trials``); None if it cannot tell (a glob, whose
    options the check writes out, or an exotic sweeper syntax)."""
    from heli_cli.overrides import sweep_job_count

    try:
        return sweep_job_count(overrides)
    except Exception:  # the table still counts what ran
        return None


@dataclass
class SweepOutcome:
    sweep_dir: Path
    table: object = None  # pandas.DataFrame of the jobs found, or None if no folder was made
    expected: int | None = None
    hydra_exit: int = 0
    counts: dict = field(default_factory=dict)
    failures: list[tuple[str, str]] = field(default_factory=list)
    table_error: str | None = None  #: why the table files are not written, or None

    @property
    def table_written(self) -> bool:
        return self.table is not None and self.table_error is None

    @property
    def jobs(self) -> int:
        return 0 if self.table is None else len(self.table)

    @property
    def not_run(self) -> int:
        return max((self.expected or 0) - self.jobs, 0)

    @property
    def failed(self) -> int:
        return len(self.failures) + self.not_run


class SweepInterrupted(KeyboardInterrupt):
    """A signal stopped the sweep after its folder was claimed; ``outcome`` tells whether its table was written."""

    def __init__(self, outcome: SweepOutcome):
        super().__init__()
        self.outcome = outcome


def call_hydra(args: list[str], config_errors: bool = False, checked=None) -> int:
    """Hand ``args`` to Hydra in this process (``task.launch``); 0, or 1 when Hydra itself failed.

    ``config_errors``: a composition error comes back as one ConfigError (the
    arguments were checked before, so this is a last line of defence); otherwise
    it is printed as one line and the exit code is 1. ``checked``: what the check of
    these arguments passed and started (``launch.checked_sweep.CheckedSweep``), the sweep's task.
    """
    from heli_cli.errors import ConfigError
    from heli_cli.config.compose import one_line
    from heli_cli.launch.task import launch

    try:
        launch(args, task=checked)
    except ConfigError:
        raise
    except Exception as exc:  # composition (unknown option, key, type) or a launcher that failed
        if config_errors:
            raise ConfigError("override", one_line(exc)) from exc
        print(f"heli: hydra: {one_line(exc)}", file=sys.stderr)
        return 1
    return 0


def launch_request(request, root: Path = SWEEP_ROOT):
    """``(request, sweep folder)``: the request as ``run_sweep`` hands it to Hydra, its ``hydra.sweep.dir`` fixed
    (``RunRequest.with_folder``) and, when the sweep's jobs can be counted, their number for the k/N of each job
    line (Hydra's run_job sets it around the task wherever the job runs, then restores it). The check composes
    with the same list (``launch.run.prepare``); a request made by it comes back as it is."""
    from heli_cli.environment import JOBS_ENV

    request, sweep_dir = request.with_folder("hydra.sweep.dir", root)
    expected = request.expected_jobs
    line = f"++hydra.job.env_set.{JOBS_ENV}={expected}"
    if expected is not None and request.args[-1:] != (line,):
        request = request.with_args([*request.args, line])
    return request, sweep_dir


def run_sweep(request, root: Path = SWEEP_ROOT, checked=None) -> SweepOutcome:
    """Claim the sweep folder, launch the multirun, then write ``metrics.parquet``/``metrics.csv`` whatever happened.

    The folder must be new or empty, or the sweep being resumed (``heli run --resume``);
    it stays locked while the sweep runs (``heli_cli.sinks.folders``). Raises
    FolderError before anything runs otherwise, and ``SweepInterrupted`` for a
    signal. A table that cannot be written is the outcome's ``table_error``.
    ``request``: the command line read once (``launch.run.RunRequest``); ``checked``: what the
    check of ``args`` passed and started (``launch.checked_sweep.CheckedSweep``), or None.
    """
    from heli_cli.sinks.folders import claim
    from heli_cli.sinks.run_folder import SWEEP_MARKER
    from heli_cli.tables.collect import FAILED
    from heli_cli.launch.resume import RESUME_OVERRIDE
    from heli_cli.launch.callbacks import caller_writes_table

    request, sweep_dir = launch_request(request, root)
    outcome = SweepOutcome(sweep_dir=sweep_dir, expected=request.expected_jobs)
    args = list(request.args)
    with claim(sweep_dir, "hydra.sweep.dir", sweep_marker=SWEEP_MARKER, resume=RESUME_OVERRIDE in args):
        try:
            with caller_writes_table():  # below, once
                outcome.hydra_exit = call_hydra(args, checked=checked)
        except KeyboardInterrupt:
            raise SweepInterrupted(outcome) from None
        finally:
            _write_table(outcome)
    if outcome.table is not None and len(outcome.table):
        table = outcome.table
        outcome.counts = table["status"].value_counts(sort=False).to_dict()
        bad = table[table["status"].isin(FAILED)]
        outcome.failures = [(Path(str(p)).name, str(e)) for p, e in zip(bad["path"], bad["error"])]
    return outcome


def _write_table(outcome: SweepOutcome) -> None:
    """The sweep's table from its job folders, if it has any; a file not written is ``outcome.table_error``."""
    from heli_cli.errors import KeyedError
    from heli_cli.tables.sweep_table import TableNotWritten, write_sweep_table

    if not any(outcome.sweep_dir.iterdir()):
        return
    try:
        outcome.table = write_sweep_table(outcome.sweep_dir)
    except TableNotWritten as exc:
        outcome.table = exc.table
        outcome.table_error = f"sweep table: {shown(exc.path)} not written: {exc.strerror}"
    except KeyedError as exc:  # a table path that is not a regular file
        outcome.table_error = f"sweep table: {exc}"


def table_note(outcome: SweepOutcome | None) -> str:
    """What the sweep folder's table is, for a line on the terminal: written, or not and why."""
    if outcome is None or outcome.table is None:
        return "no table written"
    return outcome.table_error or "table written"


def _recordings_left(outcome: SweepOutcome) -> bool:
    """Whether the sweep left its jobs' recordings to ``heli view`` (``launch.recordings``; its first job tells)."""
    if outcome.jobs <= recordings.SWEEP_RECORDINGS_MAX:
        return False
    try:
        return bool(recordings.missing_recordings(Path(str(outcome.table["path"].iloc[0]))))
    except Exception:  # noqa: BLE001  a note on the terminal, not a result
        return False


def search_best(sweep_dir: Path) -> str | None:
    """A search's line (``hydra/sweeper=optuna``): its best values and objective (a multi-objective search: how many
    trials are Pareto-optimal), from the file the sweeper wrote at its end (``run_folder.SEARCH_RESULT``); None for
    a sweep without it."""
    from heli_cli.sinks.run_folder import SEARCH_RESULT, load_yaml

    path = sweep_dir / SEARCH_RESULT
    result = load_yaml(path)
    if isinstance(result, dict) and isinstance(result.get("solutions"), list):  # a multi-objective search
        return f"search: {len(result['solutions'])} Pareto-optimal trial(s); {shown(path)}"
    if not isinstance(result, dict) or not isinstance(result.get("best_params"), dict):
        return None
    params = " ".join(f"{k}={v}" for k, v in result["best_params"].items())
    return f"search: best {params}, objective {result.get('best_value')}; {shown(path)}"


def report(outcome: SweepOutcome) -> str | None:
    """Print the sweep's one-line summary; return the failure message, if any."""
    import typer

    from heli_cli.sinks.run_folder import TABLE_NAMES

    counts = ", ".join(f"{n} {s}" for s, n in outcome.counts.items()) or "no jobs"
    where = f"{shown(outcome.sweep_dir)}/{{{','.join(TABLE_NAMES)}}}" if outcome.table_written else (
        "not written" if outcome.table_error else "no table")
    typer.echo(f"sweep {shown(outcome.sweep_dir)}: {outcome.jobs} job(s): {counts}; table: {where}")
    best = search_best(outcome.sweep_dir)
    if best is not None:
        typer.echo(best)
    if _recordings_left(outcome):
        typer.echo(f"recordings: made on request (a sweep of more than {recordings.SWEEP_RECORDINGS_MAX} jobs): "
                   f"heli view {shown(outcome.sweep_dir)} makes them")
    if outcome.jobs:
        from rich.console import Console

        from heli_cli.sinks.terminal import print_next

        print_next(outcome.sweep_dir, Console(), folder_line=False)
    problems = [outcome.table_error] if outcome.table_error else []
    if outcome.failed:
        total = max(outcome.expected or 0, outcome.jobs)
        first = f": {outcome.failures[0][0]}: {outcome.failures[0][1]}" if outcome.failures else ""
        extra = f" ({outcome.not_run} never ran)" if outcome.not_run else ""
        problems.append(f"{outcome.failed} of {total} job(s) failed{extra}{first}")
    elif outcome.hydra_exit:
        problems.append(f"the sweep stopped with exit code {outcome.hydra_exit} (see Hydra's message above)")
    return "; ".join(problems) or None
