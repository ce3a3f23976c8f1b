"""``heli experiment NAME [OVERRIDES...]``: run a named study and write its tables."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

EXPERIMENT_ROOT = Path("outputs") / "experiments"


def merge_overrides(study: tuple[str, ...], extra: list[str]) -> list[str]:
    """The study's overrides, with any key given again in ``extra`` replaced by the extra one."""
    from heli_cli.overrides import key_of

    replaced = {key_of(e) for e in extra if not e.startswith("-")}
    return [o for o in study if key_of(o) not in replaced] + list(extra)


def write_tables(study, sweep_dir: Path):
    """Shape and write every table of the study into ``<sweep>/tables/``; returns the step context."""
    from heli_cli.studies.steps import StudyContext
    from heli_cli.tables import export
    from heli_cli.tables.collect import collect
    from heli_cli.tables.query import shape

    full = collect([sweep_dir])
    out_dir = sweep_dir / "tables"
    context = StudyContext(study, sweep_dir, full, out_dir=out_dir)
    for spec in study.tables:
        shaped = shape(full, spec.where, spec.columns, spec.group_by, spec.agg, spec.sort, spec.desc)
        context.tables[spec.name] = shaped
        context.files[spec.name] = [export.write(shaped, out_dir / f"{spec.name}{export.EXTENSIONS[fmt]}", fmt, spec.precision,
                                                 units=True)  # Markdown and LaTeX headers with units, as heli table's
                                    for fmt in spec.formats]
    return context


def _print_help(ctx: typer.Context, name: Optional[str]) -> None:
    """The command's help, and with a study's name that study's (size, time, sweep, tables)."""
    typer.echo(ctx.get_help())
    if name:
        from heli_cli.cli.common import fail
        from heli_cli.studies.spec import StudyError, load

        try:
            study = load(name)
        except StudyError as exc:
            fail(str(exc))
        typer.echo("")
        typer.echo(study.help_text())


def experiment(
    ctx: typer.Context,
    name: Optional[str] = typer.Argument(None, help="Study name (a YAML in experiments/); omit to list the studies."),
    show_help: bool = typer.Option(False, "--help", "-h",
                                   help="Show this message, and with NAME the study's size, time and sweep; exit."),
    resume: Optional[Path] = typer.Option(None, "--resume", metavar="SWEEP_DIR",
                                          help="Finish an earlier run of this study in SWEEP_DIR, then write its tables."),
) -> None:
    """Run a named study (a sweep) and write its tables into <sweep>/tables/. Extra arguments are
    Hydra overrides added to the study's, e.g. `heli experiment paper_cases hydra/launcher=local_parallel`."""
    if show_help:  # a flag read here, not typer's eager one: the study's name is known by now
        _print_help(ctx, name)
        return
    from heli_cli.cli.common import fail, interrupted_sweep, signals_interrupt
    from heli_cli.studies.spec import StudyError, available, load

    if name is None:
        for study_name, source in available().items():
            try:
                typer.echo(f"{study_name}: {load(study_name).description}")
            except StudyError as exc:
                typer.echo(f"{study_name}: (broken: {exc})")
        return
    try:
        study = load(name)
    except StudyError as exc:
        fail(str(exc))
    from heli_cli.launch import run as launch_run
    from heli_cli.launch import sweep
    from heli_cli.launch.run import RunRequest
    from heli_cli.overrides import quote_case
    from heli_cli.errors import KeyedError

    extra = [a for a in ctx.args if a not in sweep.MULTIRUN_FLAGS]
    sweep_dir = outcome = None  #: the sweep's folder, once it is known; what the sweep returned
    if resume is not None:
        from heli_cli.launch.resume import ResumeError, resume_args

        try:
            args = resume_args(resume, quote_case(extra))
        except ResumeError as exc:
            fail(str(exc))
    else:
        args = ["-m", *quote_case(merge_overrides(study.overrides, extra))]
    try:
        args, folder = sweep.with_sweep_dir(args, EXPERIMENT_ROOT / study.name)
        request = RunRequest.parse(args)
        # the path of heli run -m: every job checked, its plan and composition kept for the launch, its workers
        with launch_run.sweep_start(request, resume, single=False) as checked:
            request = launch_run.prepare(request, checked=checked)
            # the file that runs, said once the check passed (bad input stays one line)
            typer.echo(f"study {study.name}: {Path(study.path).absolute()}", err=True)
            sweep_dir = folder
            with signals_interrupt():  # SIGTERM as Ctrl-C: the job that runs records it, the table is written
                outcome = sweep.run_sweep(request, checked=checked)
    except KeyedError as exc:  # a bad value, or a folder that is not new, empty or this study's sweep
        fail(str(exc).removeprefix("override: "))
    except KeyboardInterrupt as exc:
        fail(interrupted_sweep(sweep_dir, getattr(exc, "outcome", outcome), f"heli experiment {study.name} --resume"),
             code=130)
    problem = sweep.report(outcome)
    if outcome.table is not None and len(outcome.table):
        from heli_cli.studies.steps import resolve
        from heli_cli.tables.query import QueryError

        try:
            context = write_tables(study, outcome.sweep_dir)
        except (QueryError, KeyedError) as exc:  # a bad table spec, or a table path heli must not replace
            fail(f"{study.name}: tables: {exc}")
        for files in context.files.values():
            for path in files:
                typer.echo(f"wrote {path}")
        for step in study.post:
            resolve(step)(context)
    if problem:
        fail(problem, code=1)
