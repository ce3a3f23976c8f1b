"""The Hydra task of ``heli run``, and how heli hands its arguments to Hydra.

Running through Hydra itself keeps ``-m`` (multirun), sweeper and launcher
plugins, ``--cfg job`` and the ``.hydra/`` snapshot working. ``launch`` calls
Hydra with the argument list it is given (never ``sys.argv``) and lets errors
rise as exceptions (never through the environment); a single run's result is
the task's return value.
"""

from __future__ import annotations

import copy
import functools
import math
import os
import sys
from contextlib import nullcontext
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import OmegaConf

from heli_cli.config.schema import register
from heli_cli.launch.plugins import register_plugins
from heli_cli.environment import JOBS_ENV, RESUME_ENV
from heli_cli.launch.recordings import on_request, without_recording
from heli_cli.overrides import slug

register()
register_plugins()

CONFIG_PATH, CONFIG_NAME = "pkg://heli_cli.conf", "config"

#: What ``launch`` appends to a multirun's overrides: the last of its ``hydra.overrides.hydra``, which the check of
#: its jobs composes with too (``launch.run.prepare``).
MULTIRUN_MODE = "hydra.mode=MULTIRUN"

if not OmegaConf.has_resolver("heli_slug"):
    OmegaConf.register_new_resolver("heli_slug", slug)


def run_job(cfg, planned=None) -> dict | ObjectiveValue:
    """One job, in the folder Hydra made for it; returns ``{"status", "error", "run_dir"}``, or in a sweep with
    ``objective`` set, that metric's value for the sweeper to minimise (``objective_value``).

    ``planned`` (``launch.job.PlannedJob``): the plan, and perhaps the simulation,
    that the caller made already (a launcher binds it with functools.partial).

    Only status and error travel back (not metrics or provenance): a sweep's memory
    stays flat in its length. Everything else is in the job folder.
    """
    from heli_cli.launch.job import execute
    from heli_cli.sinks.parent_death import die_with_pool_parent

    die_with_pool_parent()  # a joblib (loky) worker: it must not go on writing folders when heli is killed
    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    overrides = list(hc.overrides.task)
    multirun = hc.mode == RunMode.MULTIRUN
    if multirun and os.environ.get(RESUME_ENV) == "1":
        from heli_cli.launch.job import finished

        done = finished(cfg, run_dir)
        if done is not None:
            if cfg.output.summary:
                _job_line(done, run_dir, skipped=True, number=job_number(hc))
            if cfg.get("objective") is not None:
                return objective_value(done, cfg.objective)
            return {"status": done["status"], "error": done.get("error"), "run_dir": str(run_dir), "skipped": True}
    plan = planned.plan if planned is not None else _plan_or_none(cfg)
    if multirun and on_request(plan):  # a long sweep: heli view makes the job's recording when asked
        plan = without_recording(plan)
    awaited = planned.simulation if planned is not None else None
    defer = planned.defer if planned is not None else None
    line = multirun and plan is not None and plan.output.summary  # one line per sweep job, not a summary
    if line and defer is not None:
        defer = _LineAfterWrite(defer, run_dir, job_number(hc))
    # parallel workers share one terminal: their bars would overwrite each other, the job lines suffice
    in_process = not multirun or str(hc.launcher.get("_target_", "")).endswith(("BasicLauncher", "BatchedLauncher"))
    # a Monte Carlo study shows its own bar over scenarios (sinks/mc_report.py: study_progress)
    show = in_process and plan is not None and plan.study is None and awaited is None and sys.stderr.isatty()
    try:
        if show:  # rich (terminal.py) only when a bar is drawn
            from heli_cli.launch.job import kernel_compiles
            from heli_cli.sinks.terminal import progress_bar

            bar = progress_bar(plan.experiment.solver.horizon, "simulating", compiling=kernel_compiles(plan))
        else:
            bar = nullcontext()
        with bar as progress:
            payload = execute(cfg, run_dir, overrides, progress, plan=plan, defer=defer, awaited=awaited)
    except KeyboardInterrupt:
        from heli_cli.launch.job import mark_interrupted

        mark_interrupted(run_dir)  # stopped before execute() began
        raise
    payload["run_dir"] = str(run_dir)
    if line:
        if not getattr(defer, "used", False):  # else the launcher's writer prints it, after the files
            _job_line(payload, run_dir, number=job_number(hc))
    elif plan is None or plan.output.summary:
        _report(payload, overrides, run_dir)
    if multirun and cfg.get("objective") is not None:
        return objective_value(payload, cfg.objective)
    return {"status": payload["status"], "error": payload["error"], "run_dir": str(run_dir)}


class ObjectiveValue(float):
    """What a sweep job with ``objective`` set returns: the metric's value, a float for the sweeper to minimise
    (Optuna's sweeper takes ``float(return_value)``), that carries the job's ``status`` for heli
    (the batched launcher's overlay reads the status of what a job returned)."""

    def __new__(cls, value: float, status: str):
        self = super().__new__(cls, value)
        self.status = status
        return self

    def __reduce__(self):  # a launcher that returns it from another process (joblib, submitit)
        return ObjectiveValue, (float(self), self.status)


class ObjectiveValues(list):
    """What a sweep job with a list ``objective`` returns: one ``ObjectiveValue`` per metric, in order, for a
    multi-objective sweeper (Optuna's takes ``[float(v) for v in return_value]``), carrying the job's ``status``."""

    def __init__(self, values, status: str):
        super().__init__(values)
        self.status = status

    def __reduce__(self):
        return ObjectiveValues, (list(self), self.status)


def objective_value(payload: dict, metric) -> ObjectiveValue | ObjectiveValues:
    """What a sweep job with ``objective=METRIC`` returns to its sweeper, which minimises it: the metric's value
    from the job's ``metrics.json`` payload (a name without its axis suffix, ``rmse_z1``: the mean of its two
    axes); +inf for a job whose status is not ``ok`` (the barrier crossed, diverged, failed) or that has no finite
    value of it, so a search never takes such a job as its best. A list of metrics: an ``ObjectiveValues``."""
    if not isinstance(metric, str):
        return ObjectiveValues([objective_value(payload, name) for name in metric], payload.get("status"))
    metrics = (payload.get("metrics") or {}) if payload.get("status") == "ok" else {}
    values = [metrics.get(metric)] if metric in metrics else [metrics.get(f"{metric}_{axis}") for axis in (1, 2)]
    ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values)
    return ObjectiveValue(math.fsum(values) / len(values) if ok else math.inf, payload.get("status"))


class _LineAfterWrite:
    """A launcher's ``defer`` (``launch.job.PlannedJob``) that prints the job's line once the deferred files are
    written, on the launcher's writer thread: the line then says what ``metrics.json`` says (the status, the
    job's wall time), and none is printed for a job whose files were never written. ``used``: a write came."""

    def __init__(self, defer, run_dir: Path, number: str):
        self.defer, self.run_dir, self.number, self.used = defer, run_dir, number, False

    def __call__(self, write) -> None:
        self.used = True
        self.defer(lambda: _job_line(write(), self.run_dir, number=self.number))


def _plan_or_none(cfg):
    """The job's plan, or None when its config is bad (``execute`` then records the error as the job's status)."""
    from heli_cli.config.plan import build_plan

    try:
        return build_plan(cfg)
    except Exception:
        return None


#: ``@hydra.main`` over the task, for a sweep started from Python with ``sys.argv`` as its arguments.
hydra_task = hydra.main(version_base="1.3", config_path=CONFIG_PATH, config_name=CONFIG_NAME)(run_job)


def launch(args: list[str], task=None):
    """Run Hydra on ``args`` (overrides and Hydra's flags) in this process.

    Returns the single run's result (``run_job``'s dict), the sweeper's job returns
    for a multirun, or None for the flags that only print (``--cfg``, ``--help``,
    ``--info``, ``-sc``). Composition errors and launcher failures are raised.
    ``task``: a multirun's task function instead of ``run_job`` (``launch.checked_sweep.CheckedSweep``: what the
    check of its jobs passed and started).
    """
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser  # noqa: F401  (loads the grammar)
    from hydra.core.utils import JobStatus

    from heli_cli.config.hydra_args import args_parser
    from heli_cli.overrides import parse_hydra_args

    parsed = parse_hydra_args(args, args_parser())
    if parsed.shell_completion:
        _shell_completion(parsed)
        return None
    if parsed.help or parsed.hydra_help or parsed.cfg or parsed.info:
        _print_only(args)
        return None
    app, config_name = _hydra(parsed)
    try:
        if parsed.multirun:
            return app.multirun(config_name=config_name, task_function=run_job if task is None else task,
                                overrides=[*parsed.overrides, MULTIRUN_MODE])
        job = app.run(config_name=config_name, task_function=run_job, overrides=[*parsed.overrides, "hydra.mode=RUN"])
        return job.return_value if job.status == JobStatus.COMPLETED else None
    finally:
        GlobalHydra.instance().clear()


def _print_only(args: list[str]) -> None:
    """``--help``, ``--hydra-help``, ``--info``, ``--cfg``: Hydra prints them from ``hydra.main`` (``hydra_task``),
    which reads ``sys.argv``; it is set to ``args`` for the call. An error (a bad override) is raised
    as ``SystemExit`` with a non-zero code, as Hydra ends it."""
    from heli_cli.overrides import hydra_order

    argv = sys.argv
    sys.argv = [argv[0] if argv else "heli", *hydra_order(args)]
    try:
        hydra_task()
    except SystemExit as exc:
        if exc.code not in (0, None):
            raise
    finally:
        sys.argv = argv


def _hydra(parsed):
    """Hydra's app object for heli's config (and ``--config-dir``), and the config name."""
    from heli_cli.config.hydra_private import hydra_app

    return hydra_app(CONFIG_PATH, parsed.config_dir), parsed.config_name or CONFIG_NAME


class RunCallbacks:
    """The callbacks of ``cfg.hydra.callbacks``, instantiated in their order, called as ``Hydra.run`` calls them.

    A hook runs on each callback in order (``on_run_end`` and ``on_job_end`` in the reverse order); a callback
    that raises is a warning naming it, the hook and the error, never an error of the run.
    """

    def __init__(self, cfg) -> None:
        from hydra.utils import instantiate

        nodes = OmegaConf.select(cfg, "hydra.callbacks")
        self.callbacks = [instantiate(node) for node in nodes.values()] if nodes else []

    def _notify(self, hook: str, reverse: bool = False, **kwargs) -> None:
        import warnings

        for callback in reversed(self.callbacks) if reverse else self.callbacks:
            try:
                getattr(callback, hook)(**kwargs)
            except Exception as exc:
                warnings.warn(f"Callback {type(callback).__name__}.{hook} raised {type(exc).__name__}: {exc}")

    def on_run_start(self, config, **kwargs) -> None:
        self._notify("on_run_start", config=config, **kwargs)

    def on_run_end(self, config, **kwargs) -> None:
        self._notify("on_run_end", reverse=True, config=config, **kwargs)

    def on_job_start(self, config, *, task_function, **kwargs) -> None:
        self._notify("on_job_start", config=config, task_function=task_function, **kwargs)

    def on_job_end(self, config, job_return, **kwargs) -> None:
        self._notify("on_job_end", reverse=True, config=config, job_return=job_return, **kwargs)


class SingleRun:
    """One run composed and checked once: ``heli run`` composes its config a single time.

    ``SingleRun(args, parsed)`` (``parsed``: Hydra's parse of ``args``, when the caller
    has it: ``launch.run.RunRequest.hydra_args``) composes the config with its ``hydra`` node (what Hydra's
    ``Hydra.run`` composes), checks the Hydra node (``guard.check_hydra_node``) and
    builds the run plan, raising ConfigError before any folder exists. ``run()``
    then does the rest of ``Hydra.run`` on that same config: logging, callbacks,
    Hydra's ``run_job`` sequence with ``run_job`` as the task (the batched
    launcher's ``_run_job``, which writes the ``.hydra/`` snapshot atomically). Use
    it as a context manager (Hydra's global state is cleared on leaving).
    """

    def __init__(self, args: list[str], parsed=None):
        from hydra.core.global_hydra import GlobalHydra
        from hydra.types import RunMode
        from omegaconf import open_dict, read_write

        from heli_cli.config.compose import one_line
        from heli_cli.config.guard import GuardError, check_hydra_node
        from heli_cli.config.plan import build_plan
        from heli_cli.config.yaml_text import ConfigText
        from heli_cli.config.hydra_args import args_parser
        from heli_cli.errors import ConfigError
        from heli_cli.overrides import parse_hydra_args

        parsed = parse_hydra_args(args, args_parser()) if parsed is None else parsed
        try:
            self.app, self.config_name = _hydra(parsed)
            self.cfg = self.app.compose_config(config_name=self.config_name, overrides=[*parsed.overrides, "hydra.mode=RUN"],
                                               with_log_configuration=False, run_mode=RunMode.RUN)
            check_hydra_node(self.cfg.hydra)
            job_cfg = copy.deepcopy(self.cfg)  # what Hydra's run_job hands the task: the config without hydra
            with read_write(job_cfg), open_dict(job_cfg):
                del job_cfg["hydra"]
            self.job_cfg, self.text = job_cfg, ConfigText(job_cfg)  # the snapshot's config.yaml and the hash: one dump
            self.plan = build_plan(job_cfg, text=self.text)
        except GuardError as exc:
            GlobalHydra.instance().clear()
            raise ConfigError(exc.key, str(exc).removeprefix(f"{exc.key}: ")) from exc
        except ConfigError:
            GlobalHydra.instance().clear()
            raise
        except Exception as exc:  # composition: an unknown option, key or type
            GlobalHydra.instance().clear()
            raise ConfigError("override", one_line(exc)) from exc

    def __enter__(self) -> "SingleRun":
        return self

    def __exit__(self, *exc) -> None:
        from hydra.core.global_hydra import GlobalHydra

        GlobalHydra.instance().clear()

    def run(self) -> dict | None:
        """The job (``run_job``'s result dict), as ``Hydra.run`` runs it; None if the task raised.

        A snapshot that cannot be written ends the job before it starts: status
        ``error`` naming the file and the reason, recorded in ``metrics.json`` when the
        folder takes it.
        """
        from hydra.core.utils import JobStatus, configure_log
        from hydra.types import HydraContext

        from heli_cli.launch.batched import _run_job
        from heli_cli.launch.job import PlannedJob

        cfg = self.cfg
        run_dir = Path(os.path.abspath(str(cfg.hydra.run.dir)))
        configure_log(cfg.hydra.hydra_logging, cfg.hydra.verbose)
        callbacks = RunCallbacks(cfg)
        callbacks.on_run_start(config=cfg, config_name=self.config_name)
        task = functools.partial(run_job, planned=PlannedJob(self.plan))  # the plan built by the check
        try:
            ret = _run_job(HydraContext(config_loader=self.app.config_loader, callbacks=callbacks), task, cfg,
                           self.job_cfg, self.text, str(run_dir))
        except OSError as exc:  # the .hydra/ snapshot (the task records any later failure itself)
            return _not_started(run_dir, exc, list(cfg.hydra.overrides.task))
        callbacks.on_run_end(config=cfg, config_name=self.config_name, job_return=ret)
        return ret.return_value if ret.status == JobStatus.COMPLETED else None


def _not_started(run_dir: Path, exc: OSError, overrides: list[str]) -> dict:
    """The result of a job whose folder could not be set up (``exc``), recorded in its ``metrics.json`` if it can be."""
    from heli_cli.sinks.run_folder import write_metrics

    where = exc.filename if exc.filename is not None else run_dir
    try:
        where = Path(where).relative_to(run_dir)
    except ValueError:
        pass
    error = f"{where} not written: {exc.strerror or exc}"
    try:
        write_metrics(run_dir, {"status": "error", "error": error, "message": "", "overrides": overrides, "metrics": {}})
    except OSError:  # a folder that takes no file: the terminal has the only record
        pass
    return {"status": "error", "error": error, "run_dir": str(run_dir)}


def _shell_completion(parsed) -> None:
    """``heli run -sc query=bash`` (what Hydra's bash script calls, with COMP_LINE set) and ``-sc install=bash``.

    Hydra's own ``-sc`` reads the words after the program name as overrides, so
    ``heli run`` would be an override; this strips ``heli run`` and completes with
    ``config.completion.complete_words``. ``install`` prints heli's completion script.
    """
    import shlex

    from heli_cli.config.completion import complete_words

    command, _, shell = (parsed.overrides[0] if parsed.overrides else "").partition("=")
    if command == "query":
        words = shlex.split(os.environ.get("COMP_LINE", ""))
        new_word = os.environ.get("COMP_LINE", "").endswith(" ")
        while words and words[0] not in ("run",):
            words.pop(0)
        words = words[1:]
        incomplete = "" if new_word or not words else words.pop()
        print(" ".join(complete_words(words, incomplete)))
        return
    from typer.completion import get_completion_script  # typer.completion: the module typer documents for completion

    print(get_completion_script(prog_name="heli", complete_var="_HELI_COMPLETE", shell=shell or "bash"))


def job_number(hc) -> str:
    """``k/N`` of a sweep job: Hydra's job number (from 0) plus one, over the sweep's length.

    N comes from ``environment.JOBS_ENV``, which ``heli run -m`` sets in every job; a
    sweep started another way (plain Hydra, an exotic sweeper) shows ``k`` alone.
    """
    k = int(hc.job.num) + 1 if hc.job.get("num") is not None else None
    total = os.environ.get(JOBS_ENV, "")
    if k is None:
        return ""
    return f"{k}/{total}" if total.isdigit() else str(k)


def _job_line(payload: dict, run_dir: Path, skipped: bool = False, number: str = "") -> None:
    """One line per sweep job (a sweep would print a table per job otherwise): ``k/N name: status, rmse, wall time``."""
    from rich.console import Console
    from rich.markup import escape

    name = f"{number} {run_dir.name}" if number else run_dir.name
    if payload["status"] == "error":
        Console(stderr=True, soft_wrap=True).print(f"[red]error[/red] {escape(name)}: {escape(str(payload['error']))}", highlight=False)
        return
    from heli_cli.metrics.labels import LABELS, RUN_LABELS

    m, rmse_z1, wall = payload.get("metrics") or {}, LABELS["rmse_z1"], RUN_LABELS["wall_time_s"]
    rmse = "/".join(rmse_z1.fmt.format(m[k]) if isinstance(m.get(k), (int, float)) else "-" for k in ("rmse_z1_1", "rmse_z1_2"))
    note = "skipped (done)" if skipped else f"{wall.text} {wall.fmt.format(payload.get('wall_time_s', 0.0))} {wall.unit}"
    Console(soft_wrap=True).print(f"{escape(name)}: {payload['status']}, {rmse_z1.short} (pitch/yaw) {rmse} {rmse_z1.unit}, {note}",
                                  highlight=False)


def _report(payload: dict, overrides: list[str], run_dir: Path) -> None:
    from rich.console import Console
    from rich.markup import escape

    from heli_cli.sinks.terminal import print_summary

    console = Console()
    if payload["status"] == "error":
        Console(stderr=True).print(f"[red]error[/red] in run {escape(str(run_dir))}: {escape(str(payload['error']))}", markup=True, highlight=False)
        return
    from heli_cli.overrides import label

    title = "heli run " + label(overrides)
    if "mc" in payload:
        from heli_cli.sinks.mc_report import print_study

        print_study(payload["mc"], title, str(run_dir), console, wall_time_s=payload.get("wall_time_s"))
        return
    from heli_cli.config.loop_text import loop_text
    from heli_cli.sinks.run_folder import snapshot_config

    print_summary(payload["metrics"], title, str(run_dir), console, wall_time_s=payload.get("wall_time_s"),
                  loop=loop_text(snapshot_config(run_dir)))
    for warning in payload.get("warnings", []):
        Console(stderr=True).print(f"[yellow]warning[/yellow]: {escape(warning)}", markup=True, highlight=False)
