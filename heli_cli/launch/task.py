"""The Hydra task of ``heli run``, and how heli hands its arguments to Hydra.

Running through Hydra itself keeps ``-m`` (multirun), sweeper and launcher
plugins, ``--cfg job`` and the ``.hydra/`` snapshot working. ``launch`` calls
Hydra with the argument list it is given (never ``sys.argv``) and lets errors
rise as exceptions (never through the environment); a single run's result is
the task's return value.
"""

from __future__ import annotations

import os
import sys
from contextlib import nullcontext
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import OmegaConf

from heli_cli.config.schema import register
from heli_cli.launch.resume import ENV as RESUME_ENV
from heli_cli.overrides import slug

register()

CONFIG_PATH, CONFIG_NAME = "pkg://heli_cli.conf", "config"

if not OmegaConf.has_resolver("heli_slug"):
    OmegaConf.register_new_resolver("heli_slug", slug)


def run_job(cfg) -> dict:
    """One job, in the folder Hydra made for it; returns ``{"status", "error", "run_dir"}``.

    Only status and error travel back (not metrics or provenance): a sweep's memory
    stays flat in its length. Everything else is in the job folder.
    """
    from heli_cli.launch.job import execute

    hc = HydraConfig.get()
    run_dir = Path(hc.runtime.output_dir)
    overrides = list(hc.overrides.task)
    multirun = hc.mode == RunMode.MULTIRUN
    if multirun and os.environ.get(RESUME_ENV) == "1":
        from heli_cli.launch.job import finished

        done = finished(cfg, run_dir)
        if done is not None:
            if cfg.output.summary:
                _job_line(done, run_dir, skipped=True)
            return {"status": done["status"], "error": done.get("error"), "run_dir": str(run_dir), "skipped": True}
    from heli_cli.launch.handoff import take

    handed = take(run_dir)  # the batched launcher built the plan and ran the simulation already
    plan = handed.plan if handed is not None else _plan_or_none(cfg)
    result = handed.result if handed is not None else None
    defer = handed.defer if handed is not None else None
    # parallel workers share one terminal: their bars would overwrite each other, the job lines suffice
    in_process = not multirun or str(hc.launcher.get("_target_", "")).endswith(("BasicLauncher", "BatchedLauncher"))
    show = in_process and plan is not None and result is None and sys.stderr.isatty()
    solver = plan.experiment.solver if plan is not None else None
    if show and solver.method == "rk4" and solver.backend == "numba" and plan.experiment.loop.controller.compiled:
        from heli_cli.sim.compiled import kernel_is_cached
        from heli_cli.sinks.terminal import note_compiling

        if kernel_is_cached() is False:
            note_compiling()
    try:
        from heli_cli.sinks.terminal import progress_bar

        with progress_bar(solver.horizon, "simulating") if show else nullcontext() as progress:
            payload = execute(cfg, run_dir, overrides, progress, plan=plan, result=result, defer=defer)
    except KeyboardInterrupt:
        from heli_cli.launch.job import mark_interrupted

        mark_interrupted(run_dir)  # stopped before execute() began
        raise
    payload["run_dir"] = str(run_dir)
    if plan is not None and plan.output.summary and multirun:
        _job_line(payload, run_dir)
    elif plan is None or plan.output.summary:
        _report(payload, overrides, run_dir)
    return {"status": payload["status"], "error": payload["error"], "run_dir": str(run_dir)}


def _plan_or_none(cfg):
    """The job's plan, or None when its config is bad (``execute`` then records the error as the job's status)."""
    from heli_cli.config.plan import build_plan

    try:
        return build_plan(cfg)
    except Exception:
        return None


#: ``@hydra.main`` over the task, for a sweep started from Python with ``sys.argv`` as its arguments.
hydra_task = hydra.main(version_base="1.3", config_path=CONFIG_PATH, config_name=CONFIG_NAME)(run_job)


def launch(args: list[str]):
    """Run Hydra on ``args`` (overrides and Hydra's flags) in this process.

    Returns the single run's result (``run_job``'s dict), the sweeper's job returns
    for a multirun, or None for the flags that only print (``--cfg``, ``--help``,
    ``--info``, ``-sc``). Composition errors and launcher failures are raised.
    """
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import _run_hydra, create_automatic_config_search_path, get_args_parser
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.override_parser.overrides_parser import OverridesParser  # noqa: F401  (loads the grammar)
    from hydra.core.utils import JobStatus

    parser = get_args_parser()
    parsed = parser.parse_args(args)
    if parsed.shell_completion:
        _shell_completion(parsed)
        return None
    if parsed.help or parsed.hydra_help or parsed.cfg or parsed.info or parsed.shell_completion:
        try:
            _run_hydra(args=parsed, args_parser=parser, task_function=run_job, config_path=CONFIG_PATH,
                       config_name=CONFIG_NAME)
        except SystemExit as exc:
            if exc.code not in (0, None):
                raise
        return None
    search_path = create_automatic_config_search_path(None, None, CONFIG_PATH)
    if parsed.config_dir is not None:
        from hydra.core.config_search_path import SearchPathQuery

        config_dir = os.path.abspath(parsed.config_dir)
        if not os.path.isdir(config_dir):
            raise ValueError(f"--config-dir: {config_dir} is not a folder")
        search_path.prepend(provider="command-line", path=f"file://{config_dir}", anchor=SearchPathQuery(provider="schema"))
    config_name = parsed.config_name or CONFIG_NAME
    try:
        app = Hydra.create_main_hydra2(task_name="heli", config_search_path=search_path)
        if parsed.multirun:
            return app.multirun(config_name=config_name, task_function=run_job,
                                overrides=[*parsed.overrides, "hydra.mode=MULTIRUN"])
        job = app.run(config_name=config_name, task_function=run_job, overrides=[*parsed.overrides, "hydra.mode=RUN"])
        return job.return_value if job.status == JobStatus.COMPLETED else None
    finally:
        GlobalHydra.instance().clear()


def _shell_completion(parsed) -> None:
    """``heli run -sc query=bash`` (what Hydra's bash script calls, with COMP_LINE set) and ``-sc install=bash``.

    Hydra's own ``-sc`` reads the words after the program name as overrides, so
    ``heli run`` would be an override; this strips ``heli run`` and completes with
    ``config.options.complete``. ``install`` prints heli's completion script.
    """
    import shlex

    from heli_cli.config.options import complete

    command, _, shell = (parsed.overrides[0] if parsed.overrides else "").partition("=")
    if command == "query":
        words = shlex.split(os.environ.get("COMP_LINE", ""))
        new_word = os.environ.get("COMP_LINE", "").endswith(" ")
        while words and words[0] not in ("run",):
            words.pop(0)
        words = words[1:]
        incomplete = "" if new_word or not words else words.pop()
        print(" ".join(complete(words, incomplete)))
        return
    from typer._completion_shared import get_completion_script

    print(get_completion_script(prog_name="heli", complete_var="_HELI_COMPLETE", shell=shell or "bash"))


def _job_line(payload: dict, run_dir: Path, skipped: bool = False) -> None:
    """One line per sweep job (a sweep would print a table per job otherwise)."""
    from rich.console import Console
    from rich.markup import escape

    if payload["status"] == "error":
        Console(stderr=True, soft_wrap=True).print(f"[red]error[/red] {escape(run_dir.name)}: {escape(str(payload['error']))}", highlight=False)
        return
    from heli_cli.metrics.labels import LABELS

    m, rmse_z1 = payload.get("metrics") or {}, LABELS["rmse_z1"]
    rmse = "/".join(rmse_z1.fmt.format(m[k]) if isinstance(m.get(k), (int, float)) else "-" for k in ("rmse_z1_1", "rmse_z1_2"))
    note = "skipped (done)" if skipped else f"{payload.get('wall_time_s', 0.0):.1f} s"
    Console(soft_wrap=True).print(f"{escape(run_dir.name)}: {payload['status']}, {rmse_z1.short} {rmse} {rmse_z1.unit}, {note}",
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

        print_study(payload["mc"], title, str(run_dir), console)
        return
    print_summary(payload["metrics"], title, str(run_dir), console)
    for warning in payload.get("warnings", []):
        Console(stderr=True).print(f"[yellow]warning[/yellow]: {escape(warning)}", markup=True, highlight=False)
