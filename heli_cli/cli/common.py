"""What every ``heli`` command shares: the one-line failure, the signal handling and what a stopped run left."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import typer

#: typer context settings of the commands that hand their arguments to Hydra.
HYDRA_ARGS = {"allow_extra_args": True, "ignore_unknown_options": True}


def fail(message: str, code: int = 2) -> None:
    """One line on stderr, no traceback, non-zero exit."""
    typer.echo(f"heli: error: {message}", err=True)
    raise typer.Exit(code)


def natural(path: Path) -> list:
    """Sort key of paths: sweep jobs ``2_...`` before ``10_...``."""
    import re

    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", str(path))]


#: How soon a signal that came during an import is delivered again [s].
RETRY_S = 0.02


@contextmanager
def signals_interrupt():
    """SIGTERM raises KeyboardInterrupt like Ctrl-C, so a terminated run marks its job and keeps the rest.

    Neither is raised inside an import or inside OmegaConf (Ctrl-C only where it would
    raise anyway: not where it is ignored). In an import the exception can leave Python's
    import lock held, so that another thread's next import waits for good (a batched
    sweep's writer thread, and the sweep with it), or be swallowed by importlib's own
    cleanup, so that the stop is lost. In OmegaConf it can cut a list assignment between
    its placeholder and its item, and OmegaConf's own flag context then walks the
    half-written list on its way out and raises AttributeError in the stop's place (the
    sweep then reports a config error, not the stop). The signal is then delivered again
    ``RETRY_S`` later, until this thread is out of that code; one still held back when
    the block ends is raised there.
    """
    import inspect
    import signal

    held = _HeldSignal()
    block = inspect.currentframe().f_back.f_back  # the ``with``'s frame (below: this generator, contextlib's __enter__)
    unsafe = _unsafe_code()

    def interrupt(signum, frame):
        if _runs_code_in(frame, block, unsafe):
            held.hold(signum)
            return
        held.release()
        raise KeyboardInterrupt

    handled = [signal.SIGTERM]
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        handled.append(signal.SIGINT)
    previous = {sig: signal.signal(sig, interrupt) for sig in handled}
    try:
        yield
    finally:
        pending = held.close()  # first: no signal sent again once the previous handlers are back
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if pending:
            raise KeyboardInterrupt


class _HeldSignal:
    """A signal held back from an import: a timer sends it to the main thread again in ``RETRY_S``."""

    def __init__(self):
        import threading

        self.pending = False
        self.timer = None
        self.closed = False
        self.lock = threading.RLock()  #: the timer's send and the block's end in turn (re-entered by a handler in them)

    def hold(self, signum: int) -> None:
        import signal
        import threading

        with self.lock:
            self.pending = True
            if self.timer is not None or self.closed:  # sent again in a moment, or raised as the block ends
                return
            main = threading.main_thread().ident

            def send() -> None:
                with self.lock:
                    if self.closed or self.timer is None:
                        return
                    self.timer = None  # the handler may hold it back once more
                    signal.pthread_kill(main, signum)

            self.timer = threading.Timer(RETRY_S, send)
            self.timer.daemon = True
            self.timer.start()

    def release(self) -> bool:
        """Forget the held signal (it is raised now); whether there was one."""
        with self.lock:
            if self.timer is not None:
                self.timer.cancel()
            self.timer = None
            pending, self.pending = self.pending, False
            return pending

    def close(self) -> bool:
        """The block's end: nothing is sent again; whether a signal is still held back."""
        with self.lock:
            self.closed = True
        return self.release()


def _unsafe_code() -> tuple[str, ...]:
    """The file-name prefixes of the code a KeyboardInterrupt must not cut (``signals_interrupt``): importlib's
    machinery and OmegaConf's package (found without importing it)."""
    import os
    from importlib.util import find_spec

    spec = find_spec("omegaconf")
    return ("<frozen importlib", *(os.path.join(folder, "") for folder in spec.submodule_search_locations or ()))


def _runs_code_in(frame, block, prefixes: tuple[str, ...]) -> bool:
    """Whether ``frame`` or a frame that called it, up to ``block``, runs code from a file whose name starts with
    one of ``prefixes``: a call begun inside the block (a block that is itself inside an import, a script's, is not
    held back for that one)."""
    while frame is not None and frame is not block:
        if frame.f_code.co_filename.startswith(prefixes):
            return True
        frame = frame.f_back
    return False


def interrupted_run(run_dir: Path | None) -> str:
    """The line for one run stopped by a signal, read off the disk: its ``metrics.json`` and that file's status,
    or that nothing was written."""
    from heli_cli.launch.sweep import shown
    from heli_cli.sinks.run_folder import METRICS, read_metrics

    if run_dir is None or not run_dir.is_dir():
        return "interrupted before the run folder was made; nothing was written"
    if not (run_dir / METRICS).is_file():
        return f"interrupted; {shown(run_dir)} holds no {METRICS}"
    return f"interrupted; {shown(run_dir)} holds {METRICS} with status {read_metrics(run_dir).get('status')!r}"


def interrupted_sweep(sweep_dir: Path | None, outcome, resume: str) -> str:
    """The line for a sweep stopped by a signal, read off the disk: where its finished jobs are, whether its table
    was written (``outcome``: the ``launch.sweep.SweepOutcome`` as far as it got, or None), and ``resume`` (the
    command that finishes it, before the folder)."""
    from heli_cli.launch import sweep

    if sweep_dir is None or not sweep_dir.is_dir():
        return "interrupted before the sweep folder was made; nothing was written"
    note = sweep.table_note(outcome)
    where = sweep.shown(sweep_dir)
    return f"interrupted; finished jobs are kept in {where} ({note}); finish it with: {resume} {where}"
