"""Worker processes that simulate a sweep's jobs: a ``concurrent.futures`` process pool started at ``heli run -m``'s start.

Why processes, not threads: the compiled kernel releases the GIL, but each
simulation's Python and numpy steps (the reference and envelope tables, the
metrics: a large share of its CPU) would take it in turn with the launcher's own
thread, which composes and writes every job's folder, and the second core would
wait idle through the sweep's start (imports, the check, Hydra's setup), which
is Python work on one core. Worker processes have a GIL each:

- ``SimWorkers.start`` starts a ``ProcessPoolExecutor`` of one process per
  usable core at the start of ``heli run -m``, before numpy, Hydra or numba are
  imported. Its processes are forked at once, while this process still has one
  thread (a lock that another thread held at a fork would stay locked in the
  child); where another thread runs already, none is started and the launcher's
  threads simulate. Each worker imports the kernel's modules on the idle core
  (the pool's initializer, ``_start_worker``) while the parent imports and checks.
- ``submit(experiment)`` returns a future of ``(trajectory, metrics)``, what
  ``Experiment.run`` returns in-process: the same code on the same inputs, so the
  same numbers. Each worker keeps the tables of the scenario it simulated last
  (``sim.batch.KeptTables``) for its next job of the same scenario.
- The sweep's check starts the first jobs' simulations at once (``launch.checked_sweep``),
  and the batched launcher sends its jobs here instead of to its threads.

Failures are the pool's: an exception in a worker comes back in the future (the
task simulates the job again and records the error); a worker that dies breaks
the pool (``BrokenProcessPool`` in its futures and at every later ``submit``), and
those jobs are simulated in this process by the task. ``close`` kills and reaps
every worker (a simulation in progress is abandoned). Each worker ignores Ctrl-C
(the parent decides what an interrupt means), and on Linux the kernel kills it
when the parent ends, even mid-simulation (``sinks.parent_death``).
"""

from __future__ import annotations

import logging
import os
from concurrent.futures import Future

from heli_cli.sinks.forked_pool import ForkedPool, start_worker

log = logging.getLogger(__name__)

#: What a worker imports while the parent starts: the experiment's classes, the kernel, the metrics.
WORKER_IMPORTS = ("numpy", "heli_cli.config.experiment", "heli_cli.sim.compiled", "heli_cli.metrics.core")
#: How long ``close`` waits for its killed workers to be reaped and the pool's thread to end [s] (SIGKILL cannot be
#: caught: at once, in practice).
REAP_TIMEOUT_S = 10.0


def simulate(experiment):
    """``(trajectory, metrics)`` of ``experiment.run()``, made in this process."""
    return experiment.run()


#: A worker's tables of the scenario it simulated last (``sim.batch.KeptTables``): made by ``_start_worker``.
_KEPT = None


def _start_worker(imports: tuple[str, ...]) -> None:
    """The pool's initializer, in each worker: ``forked_pool.start_worker``, then the tables it keeps."""
    global _KEPT
    start_worker(imports)
    from heli_cli.sim.batch import KeptTables

    _KEPT = KeptTables()


def simulate_packed(experiment):
    """``simulate`` as a worker makes it: on the tables of the scenario it simulated last when this job's is the
    same (``sim.batch.KeptTables``: the same numbers, bit for bit), the trajectory's signals packed in one
    array (``pack``)."""
    from heli_cli.sim.simulate import runs_on_kernel

    try:
        loop, solver = experiment.loop, experiment.solver
        shared = _KEPT.tables(loop, solver) if _KEPT is not None and runs_on_kernel(loop, solver) else None
    except Exception:  # noqa: BLE001  the run makes its own tables, and raises what it raises in the parent
        shared = None
    traj, metrics = experiment.run() if shared is None else experiment.run(shared=shared)
    return pack(traj), metrics


def pack(traj) -> tuple:
    """A Trajectory as plain data with its signals side by side in one column-major (Fortran-ordered) array.

    The kernel's signals are strided views into its row buffer, and pickle copies
    each such view on its own; one contiguous block is one copy. Column-major, so
    that every column the job's ``timeseries.parquet`` is made of is contiguous in
    memory: ``Trajectory.to_arrow`` then copies none of them (a C-ordered block
    would leave it strided columns to gather). ``unpack`` rebuilds the same
    values, bit for bit.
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


class SimWorkers(ForkedPool):
    """A process pool that simulates experiments (see the module docstring)."""

    @classmethod
    def start(cls, count: int | None = None) -> SimWorkers | None:
        """A pool of ``count`` workers (default: the usable cores), started now, or None where forking is not
        safe: not Linux, or another thread runs already (then the launcher's threads simulate, as without workers)."""
        return cls.fork(usable_cores() if count is None else max(1, int(count)), _start_worker, (WORKER_IMPORTS,))

    def submit(self, experiment) -> Future:
        """A future of ``(trajectory, metrics)`` of ``experiment.run()``, simulated in a worker. Raises
        ``BrokenProcessPool`` once a worker has died, RuntimeError after ``close``."""
        return _unpacked(self.pool.submit(simulate_packed, experiment))

    def close(self) -> None:
        """``stop`` within ``REAP_TIMEOUT_S``: a later ``start`` in this process can fork again."""
        self.stop(REAP_TIMEOUT_S)

    def __enter__(self) -> SimWorkers:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _unpacked(packed: Future) -> Future:
    """A future of ``unpack`` of ``packed``'s trajectory; cancelling it cancels ``packed``."""
    import weakref
    from concurrent.futures import InvalidStateError

    done = Future()

    def forward(source: Future) -> None:
        try:
            if source.cancelled():
                done.cancel()
            elif source.exception() is not None:
                done.set_exception(source.exception())
            else:
                traj, metrics = source.result()
                done.set_result((unpack(traj), metrics))
        except InvalidStateError:  # cancelled here meanwhile
            pass

    # a weak reference back: ``packed`` keeps ``forward`` (and so ``done``) among its callbacks, and a cycle
    # of the two would keep each finished job's trajectory until a full collection
    source = weakref.ref(packed)
    done.add_done_callback(lambda own: own.cancelled() and source() is not None and source().cancel())
    packed.add_done_callback(forward)
    return done
