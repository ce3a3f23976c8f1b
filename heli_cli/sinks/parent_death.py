"""A worker process that ends with the process that started it, on Linux: no worker outlives its sweep.

A sweep's workers (the process pool ``launch.workers`` starts at ``heli run -m``'s
start, and the loky workers of Hydra's joblib launcher) simulate and write job
folders for the ``heli`` process that started them. Each asks as it starts (the
pool's initializer: ``die_with_pool_parent``; heli's sweeper makes it loky's too)
and a loky worker again as its task begins (``launch.task.run_job``: also under
another sweeper). When that process is killed with SIGKILL it cannot stop them:
they would go on writing folders that no one holds any more, after the sweep's
table and lock are gone. On Linux a process can ask the kernel to kill it when
its parent ends (``prctl(PR_SET_PDEATHSIG)``). The parent may have ended before
the request was made, so its pid is checked right after. Elsewhere nothing is
asked.

The kernel's "parent" is the thread that started the process: heli starts its
pool's workers from its main thread, and loky starts its workers from the thread that
submits to its pool, or from the pool's manager thread, which lives as long as
the pool's workers do.
"""

from __future__ import annotations

import os
import signal
import sys

PR_SET_PDEATHSIG = 1  #: ``<linux/prctl.h>``: the signal this process gets when its parent ends

#: The parent this process asked the kernel to watch (``die_with_parent``), or None.
_WATCHED: int | None = None


def _request(sig: int):
    """A call that asks the kernel to send this process ``sig`` when its parent ends (returns whether it was
    taken), or None off Linux or without ``prctl`` in the C library. Made before a fork, the child only calls it."""
    if not sys.platform.startswith("linux"):
        return None
    import ctypes

    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    args = (ctypes.c_ulong(sig), ctypes.c_ulong(0), ctypes.c_ulong(0), ctypes.c_ulong(0))
    return lambda: prctl(PR_SET_PDEATHSIG, *args) == 0


def die_with_parent(parent_pid: int) -> None:
    """Have the kernel SIGKILL this process when its parent ends; kill it at once if its parent is not
    ``parent_pid`` any more (the parent ended before the request). Linux only; elsewhere nothing happens."""
    global _WATCHED
    if not sys.platform.startswith("linux") or _WATCHED == parent_pid:
        return
    request = _request(signal.SIGKILL)
    asked = request is not None and request()
    if os.getppid() != parent_pid:
        os.kill(os.getpid(), signal.SIGKILL)
    if asked:
        _WATCHED = parent_pid


def ends_with_this_process(sig: int):
    """A ``preexec_fn`` for a program heli starts (the Rerun viewer): the kernel sends it ``sig`` when heli ends,
    even by SIGKILL; it exits at once if heli ended before the request. None off Linux."""
    request = _request(sig)
    if request is None:
        return None
    parent = os.getpid()

    def arm() -> None:
        request()
        if os.getppid() != parent:
            os._exit(1)

    return arm


def die_with_pool_parent() -> None:
    """In a process that ``multiprocessing`` or loky (joblib's pool) started: ``die_with_parent`` of the process
    that started it. Elsewhere (heli's own process, a Slurm or submitit job) nothing happens.

    Read off ``multiprocessing.parent_process()`` when ``multiprocessing`` is imported
    already: a pool's worker imported it to start, and a process that did not is none.
    """
    if "multiprocessing" not in sys.modules:
        return
    import multiprocessing  # waits while another thread of this process is still importing it

    parent = multiprocessing.parent_process()
    if parent is not None and parent.pid:
        die_with_parent(parent.pid)
