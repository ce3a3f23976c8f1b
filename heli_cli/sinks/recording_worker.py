"""One ``heli run``'s recording encoded in a worker process started at its start, which imports rerun meanwhile.

Kept for its speed: ``import rerun`` is a large share of a one-run process's
wall time, and only the recording needs it. With a core to spare, ``heli run``
(one run whose command line does not switch the recording off) starts a
one-process pool (``concurrent.futures``, fork context) before it imports Hydra
or numba (``recording_worker``); the worker imports rerun and ``sinks.rerun_sink``
on the other core while this process composes and simulates.
``rerun_sink.write_recording`` hands it the run's (decimated) trajectory
(``encoded``) and gets back the bytes, which this process writes itself,
atomically: the worker writes no file. ``benchmarks/bench_run_tricks.py``
measures a run with and without it side by side.

The worker is a helper, never a source of truth:
- it ignores Ctrl-C (this process decides what an interrupt means) and on Linux
  the kernel kills it when this process ends (``sinks.parent_death``);
- an exception raised by the encoding comes back and is raised here, as if the
  call had been made here;
- a worker that died, or gave no answer within ``TIMEOUT_S``, is killed and the
  encoding is made here.
"""

from __future__ import annotations

import os
from contextlib import contextmanager

from heli_cli.sinks.forked_pool import ForkedPool, start_worker

TIMEOUT_S = 120.0  #: bound on the worker's answer: its imports (rerun's) and the encoding, generously
REAP_TIMEOUT_S = 10.0  #: bound on reaping the killed worker (SIGKILL: at once, in practice)

#: What the worker imports while this process starts: the recording's modules.
RECORDING_IMPORTS = ("rerun", "heli_cli.sinks.rerun_sink")

_ACTIVE: list = []  #: the pool of this run while it is there and not used yet (at most one)


def spare_core() -> bool:
    """Whether a core is idle for the worker: the 1-minute load average below this process's usable cores minus 0.5.

    The worker costs CPU (its imports) to save wall time, which it does only on a
    core nothing else wants: on a busy machine this process imports and encodes, as without one.
    """
    try:
        return os.getloadavg()[0] < len(os.sched_getaffinity(0)) - 0.5
    except (OSError, AttributeError):
        return False


@contextmanager
def recording_worker(wanted: bool):
    """Inside, ``encoded`` encodes in a worker started on entry (none when not ``wanted``, no core is spare, or
    forking is not safe: ``ForkedPool.fork``). The worker is killed and reaped on exit: a thread left running
    would keep the next ``recording_worker`` of this process from starting."""
    worker = ForkedPool.fork(1, start_worker, (RECORDING_IMPORTS,)) if wanted and spare_core() else None
    if worker is not None:
        _ACTIVE.append(worker.pool)
    try:
        yield None if worker is None else worker.pool
    finally:
        if worker is not None:
            if worker.pool in _ACTIVE:
                _ACTIVE.remove(worker.pool)
            worker.stop(REAP_TIMEOUT_S)


def encoded(function, kwargs: dict):
    """``function(**kwargs)`` in this run's worker (one call: the worker is used up by it); None when there is
    none, or it died or gave no answer within ``TIMEOUT_S`` (the caller then makes the call itself)."""
    from concurrent.futures import TimeoutError as FutureTimeout
    from concurrent.futures.process import BrokenProcessPool

    if not _ACTIVE:
        return None
    pool = _ACTIVE.pop()
    try:
        future = pool.submit(function, **kwargs)
    except (BrokenProcessPool, RuntimeError):
        return None
    try:
        return future.result(timeout=TIMEOUT_S)
    except (BrokenProcessPool, FutureTimeout):
        return None
