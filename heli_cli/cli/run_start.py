"""The two shortcuts of one ``heli run``'s start that heli keeps for their measured speed.

Each is worth a tenth or more of a short run's time on its own;
``benchmarks/bench_run_tricks.py`` measures a run with each of them switched
off, side by side with the run as shipped.

- ``plain_run_arguments``: ``heli run ARGS`` goes to ``run_arguments`` without
  typer's parsing when typer would hand ``ARGS`` through unchanged. typer 0.29
  coerces every parameter through a pydantic ``TypeAdapter``: importing pydantic
  and building the adapters is start-up time a run does not need.
- ``collector_paused``: Python's cyclic garbage collector off for one run's
  process. Its start-up builds some million objects (numba, Hydra, the composed
  config, rerun), and the collector's passes over them would be a large share
  of the run; one job leaves a few MB of cyclic garbage, freed at exit. A sweep
  keeps the collector: its garbage grows with its jobs.
"""

from __future__ import annotations

import gc
import sys
from contextlib import contextmanager

import typer


def plain_run_arguments(argv: list[str], environ) -> list[str] | None:
    """``ARGS`` of ``heli run ARGS`` when typer would hand them to ``run`` unchanged; None otherwise.

    typer hands every argument of ``heli run`` through as it is (``HYDRA_ARGS``)
    except its own: ``-h``/``--help`` (also within short flags such as ``-mh``),
    ``--resume``, ``--max-jobs``, the first ``--`` and shell completion (an
    ``..._COMPLETE`` variable).
    """
    if argv[:1] != ["run"] or any(name.endswith("_COMPLETE") for name in environ):
        return None
    args = argv[1:]
    for arg in args:
        if arg in ("--", "--help") or arg.startswith(("--resume", "--max-jobs")) or (
                arg.startswith("-") and not arg.startswith("--") and "h" in arg):
            return None
    return args


def run_as_typer_would(run_arguments, args: list[str]) -> None:
    """``run_arguments(args)``, then exit as typer's standalone mode does with the command's outcome."""
    try:
        run_arguments(args)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except KeyboardInterrupt:
        sys.exit(130)
    except EOFError:
        typer.echo("", err=True)
        typer.echo("Aborted!", err=True)
        sys.exit(1)
    except BrokenPipeError:  # the reader of our output went away
        sys.exit(1)
    sys.exit(0)


@contextmanager
def collector_paused(pause: bool = True):
    """Python's cyclic garbage collector off inside (if ``pause``: one run, not a sweep), back as it was after."""
    was = gc.isenabled()
    if pause:
        gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()
