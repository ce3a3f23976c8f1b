"""Worker processes that simulate a sweep's jobs, forked at ``heli run -m``'s start.

Why processes, not threads: the compiled kernel releases the GIL, but each
simulation's Python and numpy steps (the reference and envelope tables, the
metrics: a large share of its CPU) would take it in turn with the launcher's own
thread, which composes and writes every job's folder, and the second core would
wait idle through the sweep's start (imports, the check, Hydra's setup), which
is Python work on one core. Worker processes have a GIL each:

- ``SimWorkers.fork`` forks one child per usable core at the start of
  ``heli run -m``, before numpy, Hydra or numba are imported (a fork is safe only
  while this process has one thread: ``sinks.helper_process``). Each child imports
  the kernel's modules on the idle core while the parent imports and checks.
- ``submit(experiment)`` sends the experiment (pickled, ~9 kB) to an idle child
  and returns a future of ``(trajectory, metrics)``, what ``Experiment.run``
  returns in-process: the same code on the same inputs, so the same numbers. One
  thread per child waits on its pipe (without the GIL).
- The sweep's check starts the first jobs' simulations at once (``launch.ahead``),
  and the batched launcher sends its jobs here instead of to its threads.

Failure isolation is as with threads: an exception in a child comes back in the
future (the task simulates the job again and records the error); a child that
dies or gives no answer within ``REPLY_TIMEOUT_S`` is killed, and that call and
the ones after it on its thread run in this process. ``close`` kills and reaps
every child (a simulation in progress is abandoned); a child whose parent is gone
exits when its pipe closes, and on Linux the kernel kills it when the parent ends,
even mid-simulation (``sinks.parent_death``). The children ignore Ctrl-C: the parent decides.
"""

from __future__ import annotations

import logging
import os
import queue
import threading

from heli_cli.sinks.helper_process import NoHelper, WorkerProcess

log = logging.getLogger(__name__)

#: What a child imports while the parent starts: the experiment's classes, the kernel, the metrics.
WORKER_IMPORTS = ("numpy", "heli_cli.config.experiment", "heli_cli.sim.compiled", "heli_cli.metrics.core")
#: Longest wait for one simulation's answer [s] (the batched launcher's own bound on a result).
REPLY_TIMEOUT_S = 3600.0


def simulate(experiment):
    """``(trajectory, metrics)`` of ``experiment.run()``: what a call in a child returns, made in this process."""
    return experiment.run()


#: A child's tables of the scenario it simulated last (``sim.batch.KeptTables``): made at its first job.
_KEPT = None


def simulate_packed(experiment):
    """``simulate`` as a child makes it: on the tables of the scenario it simulated last when this job's is the
    same (``sim.batch.KeptTables``: the same numbers, bit for bit), the trajectory's signals packed in one
    array (``pack``)."""
    global _KEPT
    from heli_cli.sim.batch import KeptTables
    from heli_cli.sim.simulate import runs_on_kernel

    if _KEPT is None:
        _KEPT = KeptTables()
    try:
        loop, solver = experiment.loop, experiment.solver
        shared = _KEPT.tables(loop, solver) if runs_on_kernel(loop, solver) else None
    except Exception:  # noqa: BLE001  the run makes its own tables, and raises what it raises in the parent
        shared = None
    traj, metrics = experiment.run() if shared is None else experiment.run(shared=shared)
    return pack(traj), metrics


def pack(traj) -> tuple:
    """A Trajectory as plain data with its signals side by side in one column-major (Fortran-ordered) array.

    The kernel's signals are strided views into its row buffer, and pickle copies
    each such view element by element; one
    contiguous block is one copy. Column-major, so that every column the job's
    ``timeseries.parquet`` is made of is contiguous in memory: ``Trajectory.to_arrow``
    then copies none of them (a C-ordered block would leave it strided columns to gather).
    ``unpack`` rebuilds the same values, bit for bit.
    """
    import numpy as np

    names = list(traj.signals)
    widths = [1 if traj.signals[n].ndim == 1 else traj.signals[n].shape[1] for n in names]
    block = np.empty((traj.t.size, sum(widths)), order="F")
    column = 0
    for name, width in zip(names, widths):
        block[:, column:column + width] = traj.signals[name].reshape(traj.t.size, width)
        column += width
    return traj.t, block, names, widths, traj.status, traj.t_end, traj.message, traj.info


def unpack(packed: tuple):
    """The Trajectory of ``pack``: its signals are views into the block, as the kernel's are into its rows."""
    from heli_cli.sim.trajectory import Trajectory

    t, block, names, widths, status, t_end, message, info = packed
    signals, column = {}, 0
    for name, width in zip(names, widths):
        signals[name] = block[:, column] if width == 1 else block[:, column:column + width]
        column += width
    return Trajectory(t, signals, status, t_end, message, info)


def usable_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


class _Closed(Exception):
    """The workers were closed while a call waited."""


#: Put in ``idle`` by ``close``: every thread that takes it puts it back and gives up.
_CLOSED = object()


class SimWorkers:
    """One child process per core that simulates experiments (see the module docstring)."""

    def __init__(self, processes: list[WorkerProcess]):
        self.processes = processes
        self.idle: queue.SimpleQueue = queue.SimpleQueue()  #: a child free for a call, or None: call in this process
        for process in processes:
            self.idle.put(process)
        self.pool = None  #: one thread per child, made at the first submit (after every fork)
        self.closed = threading.Event()
        self._lock = threading.Lock()  #: a child goes back to ``idle`` or is closed, never both

    @classmethod
    def fork(cls, count: int | None = None) -> SimWorkers | None:
        """``count`` children (default: the usable cores), or None where none can be forked: not Linux, or
        another thread runs already (then the launcher's threads simulate, as without workers).

        Unlike the one-run helper (``helper_process.spare_core``), no load rule: a
        sweep keeps every core busy either way, and its children import the kernel
        in place of this process, which then never does.
        """
        processes = []
        for _ in range(usable_cores() if count is None else max(1, int(count))):
            process = WorkerProcess.fork(WORKER_IMPORTS)
            if process is None:
                break
            processes.append(process)
        return cls(processes) if processes else None

    def submit(self, experiment):
        """A future of ``(trajectory, metrics)`` of ``experiment.run()``, simulated in a child."""
        if self.pool is None:
            from concurrent.futures import ThreadPoolExecutor

            self.pool = ThreadPoolExecutor(max_workers=len(self.processes), thread_name_prefix="heli-worker")
        return self.pool.submit(self._call, experiment)

    def _call(self, experiment):
        process = self.idle.get()  # as many threads as children: one is free (or _CLOSED)
        if process is _CLOSED:
            self.idle.put(process)
            raise _Closed
        try:
            if process is not None:
                try:
                    packed, metrics = process.call(simulate_packed, {"experiment": experiment}, timeout_s=REPLY_TIMEOUT_S)
                    return unpack(packed), metrics
                except NoHelper as exc:
                    if self.closed.is_set():
                        raise _Closed from None
                    log.warning("a simulation worker process ended (%s); its jobs run in this process", exc)
                    process = None
            return simulate(experiment)
        finally:
            with self._lock:
                if self.closed.is_set() and process is not None:
                    process.close()
                else:
                    self.idle.put(process)

    def close(self) -> None:
        """Kill and reap every child (idempotent); a call waiting on one ends at once (its thread reaps it)."""
        with self._lock:
            self.closed.set()
            while True:
                try:
                    process = self.idle.get_nowait()
                except queue.Empty:
                    break
                if process is not None and process is not _CLOSED:
                    process.close()
            self.idle.put(_CLOSED)  # a thread that comes for a child now gives up
        for process in self.processes:  # the busy ones: their calls see the pipe close
            process.kill()
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)

    def __enter__(self) -> SimWorkers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
