"""Python's cyclic garbage collector paused for the process of one ``heli run`` (not a sweep).

The one start-up shortcut of the command line kept for its measured speed
(``benchmarks/bench_run_tricks.py`` runs ``heli run`` as shipped and with the
collector left on, side by side; ``benchmarks/RESULTS.md`` has the figures).
One run's process builds about a million long-lived objects (numba, Hydra, the
composed config, rerun) and the collector's full passes over them are a tenth
of a short run; the run leaves a few MB of cyclic garbage, freed at its exit.
A sweep keeps the collector: its garbage grows with its jobs.
"""

from __future__ import annotations

import gc
from contextlib import contextmanager


def resume() -> None:
    """The collector on again, inside ``paused``: for every command but one run, once typer has told which."""
    gc.enable()


@contextmanager
def paused(pause: bool = True):
    """The collector off inside (when ``pause``), back as it was after: ``cli/app.py: main`` holds it paused
    from before typer parses the command line."""
    was = gc.isenabled()
    if pause:
        gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()
