"""A single run's recording encoded in a process forked at ``heli run``'s start (issue 15, item 5).

``import rerun`` takes ~0.4 s, a third of a one-run process, and only the
recording needs it. ``heli run`` (one run, recording not switched off on the
command line) forks a child before it imports Hydra or numba: the child imports
rerun on the other core while the parent composes and simulates, then waits.
``write_recording`` hands it the run's (decimated) trajectory and gets back the
encoded bytes (``rerun_sink.encode_recording``, the same function), which the
parent writes itself, atomically, as it always did: the child writes no file.

The child is a helper, never a source of truth:
- it ignores Ctrl-C (the parent decides what an interrupt means) and exits when
  its pipe from the parent closes, so it never outlives the run;
- an exception raised while encoding comes back and is raised in the parent,
  as if encoded there;
- a child that died, or gave no answer within ``TIMEOUT_S``, is killed and the
  parent encodes in-process instead, as without a child.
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

TIMEOUT_S = 120.0  #: bound on the child's answer: its imports (~0.5 s) and the encoding (~0.05 s for a 40 s run)

_HEADER = struct.Struct("<Q")  #: a message's length in bytes, before it
_ACTIVE: ContextVar["RecorderProcess | None"] = ContextVar("heli_rerun_process", default=None)


class ChildGone(Exception):
    """The child died, closed its pipe or did not answer in time."""


class RecorderProcess:
    """The parent's handle on the child: ``encode`` once, then ``close``."""

    def __init__(self, pid: int, to_child: int, from_child: int):
        self.pid, self._to_child, self._from_child = pid, to_child, from_child

    @classmethod
    def fork(cls) -> RecorderProcess | None:
        """A child that imports rerun now; None where forking is not safe: not Linux, or another thread runs.

        Any thread counts, native ones too (numpy's BLAS pool, rerun's, numba's):
        a lock one of them held at the fork would stay locked in the child for good.
        """
        if not sys.platform.startswith("linux") or _threads() != 1:
            return None
        request_r, request_w = os.pipe()
        reply_r, reply_w = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: never returns into the parent's code
            code = 1
            try:
                os.close(request_w)
                os.close(reply_r)
                _serve(request_r, reply_w)
                code = 0
            finally:
                os._exit(code)
        os.close(request_r)
        os.close(reply_w)
        return cls(pid, request_w, reply_r)

    def encode(self, recording: dict, timeout_s: float = TIMEOUT_S) -> bytes:
        """``rerun_sink.encode_recording(**recording)`` in the child; its exception, if it raised one, raised here.

        Raises ChildGone when the child cannot answer (it is killed then).
        """
        deadline = time.monotonic() + timeout_s
        try:
            _send(self._to_child, pickle.dumps(recording, protocol=pickle.HIGHEST_PROTOCOL), deadline)
            os.close(self._to_child)
            self._to_child = -1
            ok, value = pickle.loads(_receive(self._from_child, deadline))
        except (OSError, EOFError, pickle.UnpicklingError, ChildGone) as exc:
            self.close()
            raise ChildGone(f"the recording process gave no answer: {type(exc).__name__}: {exc}") from exc
        self.close()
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


@contextmanager
def recorder_ahead(enabled: bool = True):
    """Inside, ``write_recording`` encodes in a child forked on entry (if ``enabled`` and forking is safe).

    The child is killed on exit if it is still there (the run needed no recording, or was interrupted).
    """
    process = RecorderProcess.fork() if enabled else None
    token = _ACTIVE.set(process)
    try:
        yield process
    finally:
        _ACTIVE.reset(token)
        if process is not None:
            process.close()


def encode_ahead(recording: dict) -> bytes | None:
    """The bytes of ``recording`` from this context's child; None when there is none, or it is gone (encode here).

    One recording per child: it is used up by the first call.
    """
    process = _ACTIVE.get()
    if process is None:
        return None
    _ACTIVE.set(None)
    try:
        return process.encode(recording)
    except ChildGone:
        return None


def _threads() -> int:
    """The threads of this process, as the kernel counts them (0 if it cannot be read)."""
    try:
        return len(os.listdir("/proc/self/task"))
    except OSError:
        return 0


def _serve(request_fd: int, reply_fd: int) -> None:
    """The child: import rerun, read one request until the parent closes the pipe, answer, return."""
    import gc

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the parent's to handle; it kills this process
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    gc.disable()  # one short task: its garbage goes with the process
    from heli_cli.sinks import rerun_sink
    import rerun  # noqa: F401  the point of this process: imported while the parent works

    request = _read_all(request_fd)
    if not request:  # the parent closed the pipe without a request: no recording wanted
        return
    try:
        reply = (True, rerun_sink.encode_recording(**pickle.loads(request)))
    except Exception as exc:  # noqa: BLE001  raised again in the parent
        reply = (False, _picklable(exc))
    data = pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL)
    _send(reply_fd, data, time.monotonic() + TIMEOUT_S)


def _picklable(exc: Exception) -> Exception:
    """``exc`` if it survives pickling, else a RuntimeError with its type and text."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001
        return RuntimeError(f"{type(exc).__name__}: {exc}")


def _send(fd: int, data: bytes, deadline: float) -> None:
    """``data`` with its length before it, written within ``deadline`` (monotonic) or ChildGone."""
    view = memoryview(_HEADER.pack(len(data)) + data)
    os.set_blocking(fd, False)
    while view:
        _wait(fd, deadline, write=True)
        try:
            view = view[os.write(fd, view):]
        except BlockingIOError:
            continue


def _receive(fd: int, deadline: float) -> bytes:
    """One message written by ``_send``, read within ``deadline`` or ChildGone (also on EOF before its end)."""
    header = _read_exactly(fd, _HEADER.size, deadline)
    return _read_exactly(fd, _HEADER.unpack(header)[0], deadline)


def _read_exactly(fd: int, n: int, deadline: float) -> bytes:
    chunks, left = [], n
    while left:
        _wait(fd, deadline, write=False)
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            raise ChildGone("the pipe closed before the message ended")
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _read_all(fd: int) -> bytes:
    """The child's read of its request: one message, or b"" when the parent closed the pipe without one.

    Blocking without a bound is right here: the parent's exit, however it
    happens, closes the pipe and so ends the wait.
    """
    header = b""
    while len(header) < _HEADER.size:
        chunk = os.read(fd, _HEADER.size - len(header))
        if not chunk:
            return b""
        header += chunk
    left, chunks = _HEADER.unpack(header)[0], []
    while left:
        chunk = os.read(fd, min(left, 1 << 20))
        if not chunk:
            return b""
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)


def _wait(fd: int, deadline: float, write: bool) -> None:
    """Until ``fd`` is ready to write (or read), or ChildGone at ``deadline``."""
    left = deadline - time.monotonic()
    ready = left > 0 and any(select.select([], [fd], [], left) if write else select.select([fd], [], [], left))
    if not ready:
        raise ChildGone("timed out")
