"""The ``heli`` command line (typer). Heavy imports happen inside the commands."""

from __future__ import annotations

import sys

import typer

app = typer.Typer(
    help="heli: constrained adaptive control experiments on a 2-DOF helicopter.",
    no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
)

@app.callback()
def _group() -> None:
    """heli: constrained adaptive control experiments on a 2-DOF helicopter."""


HYDRA_ARGS = {"allow_extra_args": True, "ignore_unknown_options": True}


def fail(message: str, code: int = 2) -> None:
    """One line on stderr, no traceback, non-zero exit."""
    typer.echo(f"heli: error: {message}", err=True)
    raise typer.Exit(code)


@app.command(context_settings=HYDRA_ARGS)
def run(ctx: typer.Context) -> None:
    """Run one simulation or a sweep (-m). Arguments are Hydra overrides, e.g.
    `heli run case=1 sim.T=10`, `heli run -m case=1,2,3 hydra/launcher=joblib`."""
    from heli_cli.config.build import ConfigError
    from heli_cli.config.compose import check_overrides, quote_case

    args = quote_case(list(ctx.args))
    try:
        check_overrides(args)
    except ConfigError as exc:
        fail(str(exc).removeprefix("override: "))
    from heli_cli.cli import hydra_app

    hydra_app.RESULTS.clear()
    saved = sys.argv
    sys.argv = ["heli", *args]
    try:
        hydra_app.hydra_task()
    finally:
        sys.argv = saved
    failed = [r for r in hydra_app.RESULTS if r["status"] == "error"]
    if failed:
        fail(f"{len(failed)} of {len(hydra_app.RESULTS)} job(s) failed: {failed[0]['error']}", code=1)


from heli_cli.cli.view import view  # noqa: E402  (light: rerun is imported by the viewer process only)

app.command("view")(view)

from heli_cli.cli.verify import verify  # noqa: E402

app.command("verify")(verify)

from heli_cli.cli.plot import plot  # noqa: E402

app.command("plot")(plot)


def main() -> None:
    app()


if __name__ == "__main__":
    main()
