"""What every ``heli`` command shares: the one-line failure and the signal handling."""

from __future__ import annotations

from contextlib import contextmanager

import typer

#: typer context settings of the commands that hand their arguments to Hydra.
HYDRA_ARGS = {"allow_extra_args": True, "ignore_unknown_options": True}


def fail(message: str, code: int = 2) -> None:
    """One line on stderr, no traceback, non-zero exit."""
    typer.echo(f"heli: error: {message}", err=True)
    raise typer.Exit(code)


@contextmanager
def signals_interrupt():
    """SIGTERM raises KeyboardInterrupt like Ctrl-C, so a terminated run marks its job and keeps the rest."""
    import signal

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
