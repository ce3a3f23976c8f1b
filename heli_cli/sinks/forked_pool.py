"""A ``concurrent.futures`` process pool forked at a command's start, and its bounded end.

The sweep's simulation workers (``launch/workers.py``) and one run's recording worker
(``sinks/recording_worker.py``) are such pools. One is forked only on Linux and only while
this process has one thread: a lock that another thread held at a fork would stay locked
in the child. Its workers end with this process (``sinks.parent_death``), leave Ctrl-C to
it (this process decides what an interrupt means) and import their modules while it goes
on. ``stop`` kills and reaps them and waits, bounded, for the pool's threads to end: with
no thread left behind, a later pool of this process can fork again.

Standard library only: it is imported before numpy, Hydra or numba.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field


def native_threads() -> set[int]:
    """The kernel's ids of this process's threads, native ones too (empty if they cannot be read)."""
    try:
        return {int(name) for name in os.listdir("/proc/self/task")}
    except OSError:
        return set()


def start_worker(imports: tuple[str, ...]) -> None:
    """A pool's initializer, in each worker: end with the parent, leave Ctrl-C to it, import ``imports``."""
    import importlib
    import signal

    from heli_cli.sinks.parent_death import die_with_pool_parent

    die_with_pool_parent()  # even while it works: a parent killed outright takes its workers along
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    for name in imports:  # the point of starting early: imported while the parent works
        importlib.import_module(name)


def _ready() -> int:
    """A worker's first task: it starts the pool's processes at once."""
    return os.getpid()


@dataclass(eq=False)
class ForkedPool:
    pool: object  #: the ``ProcessPoolExecutor``
    processes: list = field(default_factory=list)  #: its ``multiprocessing.Process`` objects (their ``pid``)
    threads: list = field(default_factory=list)  #: the threads it started in this process (its manager)

    @classmethod
    def fork(cls, workers: int, initializer, initargs: tuple):
        """A pool of ``workers`` processes, forked now, or None where forking is not safe: not Linux, or another
        thread runs already."""
        if not sys.platform.startswith("linux") or len(native_threads()) != 1:
            return None
        import multiprocessing
        import threading
        from concurrent.futures import ProcessPoolExecutor

        before, threads_before = set(multiprocessing.active_children()), set(threading.enumerate())
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("fork"),
                                   initializer=initializer, initargs=initargs)
        pool.submit(_ready)  # with the fork context every worker is forked here, before the pool's own threads start
        return cls(pool, [p for p in multiprocessing.active_children() if p not in before],
                   [t for t in threading.enumerate() if t not in threads_before])

    def stop(self, timeout: float) -> None:
        """Cancel what has not begun, kill and reap every worker, and wait for the pool's threads to end, all within
        ``timeout`` [s] (idempotent); a future that waited on a worker ends at once with ``BrokenProcessPool``."""
        import threading
        import time

        self.pool.shutdown(wait=False, cancel_futures=True)
        for process in self.processes:
            process.kill()
        deadline = time.monotonic() + timeout
        for process in self.processes:
            process.join(max(0.0, deadline - time.monotonic()))
        threads = [*self.threads, *(t for t in threading.enumerate() if t.name == "QueueFeederThread")]
        for thread in threads:  # the manager ends once it has seen its workers gone, and ends the queue's feeder
            thread.join(max(0.0, deadline - time.monotonic()))
        ended = {t.native_id for t in threads if not t.is_alive()}
        while ended & native_threads() and time.monotonic() < deadline:  # a joined thread's OS thread exits just after
            time.sleep(0.001)
        self.processes, self.threads = [], []
