"""A helper process forked at ``heli run``'s start that imports slow modules ahead, then makes one call
(``HelperProcess``), or many in turn (``WorkerProcess``: a sweep's simulations, ``launch.workers``).

``import rerun`` is a large share of a one-run process's start, and only the
recording needs it. ``heli run`` (one run, recording not
switched off on the command line, a core spare) forks a child before it imports
Hydra or numba (``helper_ahead``): the child imports rerun and ``sinks.rerun_sink`` on
the other core while the parent composes and simulates, then waits.
``rerun_sink.write_recording`` hands it the run's (decimated) trajectory
(``call_ahead(encode_recording, ...)``) and gets back the encoded bytes, which
the parent writes itself, atomically: the child writes no file.

The child is a helper, never a source of truth:
- it ignores Ctrl-C (the parent decides what an interrupt means), exits when
  its pipe from the parent closes, and on Linux the kernel kills it when the
  parent ends (``sinks.parent_death``), so it never outlives the run;
- an exception raised by the call comes back and is raised in the parent, as
  if the call had been made there;
- a child that died, or gave no answer within ``TIMEOUT_S``, is killed and
  ``call_ahead`` raises ``NoHelper``: the caller makes the call itself.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import struct
import sys
import time
from contextlib import contextmanager
from contextvars import ContextVar

from heli_cli.sinks.parent_death import die_with_parent

TIMEOUT_S = 120.0  #: bound on the child's answer: its imports (rerun's) and the call (encoding a run), generously

_HEADER = struct.Struct("<Q")  #: a message's length in bytes, before it
_ACTIVE: ContextVar["HelperProcess | None"] = ContextVar("heli_helper_process", default=None)


class NoHelper(Exception):
    """There is no helper process here, or it died, closed its pipe or did not answer in time."""


class HelperProcess:
    """The parent's handle on the child: ``call`` once, then ``close``."""

    KIND = "helper process"  #: what an error message calls the child

    def __init__(self, pid: int, to_child: int, from_child: int):
        self.pid, self._to_child, self._from_child = pid, to_child, from_child

    @classmethod
    def fork(cls, imports: tuple[str, ...]) -> HelperProcess | None:
        """A child that imports the modules named in ``imports`` now; None where forking is not safe: not Linux,
        or another thread runs.

        Any thread counts, native ones too (numpy's BLAS pool, rerun's, numba's):
        a lock one of them held at the fork would stay locked in the child for good.
        """
        pipes = _fork(imports, _serve)
        return None if pipes is None else cls(*pipes)

    def call(self, function, kwargs: dict, timeout_s: float = TIMEOUT_S):
        """``function(**kwargs)`` in the child (both pickled: a module-level function goes by its name); what it
        returned, or its exception raised here. Raises NoHelper when the child cannot answer (it is killed then)."""
        try:
            return self._exchange(function, kwargs, timeout_s, last=True)
        finally:
            self.close()

    def _exchange(self, function, kwargs: dict, timeout_s: float, last: bool):
        """Send one request and wait for its answer (``last``: close the request pipe once it is sent, so the child
        knows no other comes); the child is killed and NoHelper raised when it cannot answer."""
        deadline = time.monotonic() + timeout_s
        try:
            _send(self._to_child, pickle.dumps((function, kwargs), protocol=pickle.HIGHEST_PROTOCOL), deadline)
            if last:
                os.close(self._to_child)
                self._to_child = -1
            ok, value = pickle.loads(_receive(self._from_child, deadline))
        except (OSError, EOFError, pickle.UnpicklingError, NoHelper) as exc:
            self.close()
            raise NoHelper(f"the {self.KIND} gave no answer: {type(exc).__name__}: {exc}") from exc
        if not ok:
            raise value
        return value

    def close(self) -> None:
        """Kill the child if it still runs, reap it, close the pipes (idempotent)."""
        for fd in (self._to_child, self._from_child):
            if fd >= 0:
                os.close(fd)
        self._to_child = self._from_child = -1
        if self.pid:
            try:
                os.kill(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(self.pid, 0)  # at once: SIGKILL cannot be caught or ignored
            self.pid = 0


class WorkerProcess(HelperProcess):
    """A child forked as ``HelperProcess`` is that answers calls one at a time until its pipe from the parent
    closes (``call`` keeps it; ``close`` kills it). A call the child cannot answer (it died, or gave no answer
    by the deadline) raises NoHelper, and the child is killed."""

    KIND = "worker process"

    def __init__(self, pid: int, to_child: int, from_child: int):
        import threading

        super().__init__(pid, to_child, from_child)
        self._lock = threading.Lock()  #: ``kill`` may come from another thread than the one in ``call``

    @classmethod
    def fork(cls, imports: tuple[str, ...]) -> WorkerProcess | None:
        pipes = _fork(imports, _serve_calls)
        return None if pipes is None else cls(*pipes)

    def kill(self) -> None:
        """SIGKILL the child (a ``call`` waiting on it then ends with NoHelper and closes it); safe from any thread."""
        with self._lock:
            if self.pid:
                try:
                    os.kill(self.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass

    def close(self) -> None:
        with self._lock:
            super().close()

    def call(self, function, kwargs: dict, timeout_s: float = TIMEOUT_S):
        if self._to_child < 0:
            raise NoHelper("the worker process is closed")
        return self._exchange(function, kwargs, timeout_s, last=False)


def _fork(imports: tuple[str, ...], serve) -> tuple[int, int, int] | None:
    """Fork a child that runs ``serve(imports, request_fd, reply_fd)`` and exits; ``(pid, to_child, from_child)``,
    or None where forking is not safe (not Linux, or another thread runs: see ``HelperProcess.fork``)."""
    if not sys.platform.startswith("linux") or _threads() != 1:
        return None
    request_r, request_w = os.pipe()
    reply_r, reply_w = os.pipe()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child: never returns into the parent's code
        code = 1
        try:
            die_with_parent(parent)  # even while it simulates: a parent killed outright takes its workers along
            os.close(request_w)
            os.close(reply_r)
            serve(imports, request_r, reply_w)
            code = 0
        finally:
            os._exit(code)
    os.close(request_r)
    os.close(reply_w)
    return pid, request_w, reply_r


def spare_core() -> bool:
    """Whether a core is idle for a helper: the 1-minute load average below this process's usable cores minus 0.5.

    A helper costs CPU (its imports, rerun's the largest, partly the parent's own
    again) to save wall time, which it does only on a core nothing else wants:
    on a busy machine the parent imports and calls in-process, as without one.
    """
    try:
        return os.getloadavg()[0] < len(os.sched_getaffinity(0)) - 0.5
    except (OSError, AttributeError):
        return False


@contextmanager
def helper_ahead(imports: tuple[str, ...]):
    """Inside, ``call_ahead`` calls in a child forked on entry that imports ``imports`` meanwhile (none forked when
    ``imports`` is empty, no core is spare or forking is not safe).

    The child is killed on exit if it is still there (no call was made, or the run was interrupted).
    """
    process = HelperProcess.fork(imports) if imports and spare_core() else None
    token = _ACTIVE.set(process)
    try:
        yield process
    finally:
        _ACTIVE.reset(token)
        if process is not None:
            process.close()


def call_ahead(function, kwargs: dict):
    """``function(**kwargs)`` in this context's helper process; NoHelper when there is none or it is gone.

    One call per helper: it is used up by the first.
    """
    process = _ACTIVE.get()
    if process is None:
        raise NoHelper("no helper process here")
    _ACTIVE.set(None)
    return process.call(function, kwargs)


def _threads() -> int:
    """The threads of this process, as the kernel counts them (0 if it cannot be read)."""
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return 0


def _serve(imports: tuple[str, ...], request_fd: int, reply_fd: int) -> None:
    """The child: import ``imports``, read one request until the parent closes the pipe, answer, return."""
    import gc

    gc.disable()  # one short task: its garbage goes with the process
    _start_child(imports)
    request = _read_request(request_fd)
    if not request:  # the parent closed the pipe without a request: nothing wanted
        return
    _answer(request, reply_fd)


def _serve_calls(imports: tuple[str, ...], request_fd: int, reply_fd: int) -> None:
    """A worker child: import ``imports``, then answer each request in turn until the parent closes the pipe."""
    _start_child(imports)
    while True:
        request = _read_request(request_fd)
        if not request:
            return
        _answer(request, reply_fd)


def _start_child(imports: tuple[str, ...]) -> None:
    """A child's first steps: the parent's signals are the parent's; then the imports it was forked for."""
    import importlib

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the parent's to handle; it kills this process
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    for name in imports:  # the point of this process: imported while the parent works
        importlib.import_module(name)


def _answer(request: bytes, reply_fd: int) -> None:
    """Make the call ``request`` names and send back its value, or its exception."""
    try:
        function, kwargs = pickle.loads(request)
        reply = (True, function(**kwargs))
    except Exception as exc:  # noqa: BLE001  raised again in the parent
        reply = (False, _picklable(exc))
    _send(reply_fd, pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL), time.monotonic() + TIMEOUT_S)


def _picklable(exc: Exception) -> Exception:
    """``exc`` if it survives pickling, else a RuntimeError with its type and text."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _send(fd: int, data: bytes, deadline: float) -> None:
    """``data`` with its length before it, written within ``deadline`` (monotonic) or NoHelper."""
    view = memoryview(_HEADER.pack(len(data)) + data)
    os.set_blocking(fd, False)
    while view:
        _wait(fd, deadline, write=True)
        try:
            view = view[os.write(fd, view):]
        except BlockingIOError:
            continue


def _receive(fd: int, deadline: float | None) -> bytes:
    """One message written by ``_send``, read within ``deadline`` (monotonic; None: no bound) or NoHelper (also on
    EOF before its end)."""
    header = _read_exactly(fd, _HEADER.size, deadline)
    return _read_exactly(fd, _HEADER.unpack(header)[0], deadline)


def _read_exactly(fd: int, n: int, deadline: float | None) -> bytes:
    chunks, left = [], n
    while left:
        if deadline is not None:
            _wait(fd, deadline, write=False)
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            raise NoHelper("the pipe closed before the message ended")
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _read_request(fd: int) -> bytes:
    """The child's read of its request: one message, or b"" when the parent closed the pipe without one.

    Blocking without a bound is right here: the parent's exit, however it
    happens, closes the pipe and so ends the wait.
    """
    try:
        return _receive(fd, deadline=None)
    except NoHelper:
        return b""


def _wait(fd: int, deadline: float, write: bool) -> None:
    """Until ``fd`` is ready to write (or read), or NoHelper at ``deadline``."""
    left = deadline - time.monotonic()
    ready = left > 0 and any(select.select([], [fd], [], left) if write else select.select([fd], [], [], left))
    if not ready:
        raise NoHelper("timed out")
