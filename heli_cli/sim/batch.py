"""Batched simulation: B closed loops in one call, spread over the machine's cores.

Each member is its own ``ClosedLoop`` (plant parameters, controller gains and
network, reference, envelope, disturbance with its seed) and initial state; all
share the solver settings. Members run on a pool of threads over the compiled
kernel, which releases the GIL (``nogil=True``), so ``threads`` cores work at
once. A reference and envelope, or a disturbance, shared by several members
(the same objects) are tabulated once for the whole horizon when that table
is small.

Results stream: ``iter_batch`` yields ``(index, reduce(index, trajectory))`` as
members finish, with at most ``2 * threads`` members in flight, so memory is
bounded by the reduced results, not by B trajectories.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

import numpy as np

from heli_cli.sim.closed_loop import ClosedLoop
from heli_cli.sim.solver import SolverSettings
from heli_cli.sim.trajectory import Trajectory

#: Largest shared path table kept for a whole horizon [bytes]; longer horizons tabulate per chunk.
SHARED_PATH_LIMIT = 256 * 2**20
#: The same bound for ``KeptTables``, which every worker process of a sweep holds (a 40 s run at dt = 1 ms
#: needs ~15 MB; up to ~80 s of such steps are kept, longer horizons tabulate per chunk as a single run does).
KEPT_PATH_LIMIT = 32 * 2**20

Member = tuple[ClosedLoop, np.ndarray]


def _path_table_bytes(settings: SolverSettings) -> tuple[int, int]:
    """(steps, bytes) of the whole horizon's path table: ~2.3 rows of 16 floats a step, counted as 3."""
    n_steps = (settings.grid().size - 1) * settings.log_every
    return n_steps, n_steps * 3 * 16 * 8


def default_threads() -> int:
    """Cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _shared_tables(members: Sequence[Member], settings: SolverSettings) -> list:
    """Per member, the whole-horizon tables it shares with another member, or None.

    ``(times, index, path, dist)`` as ``simulate_compiled(shared=...)`` takes
    them: the path table of a (reference, envelope) pair used by two or more
    members, and the disturbance table of a disturbance object likewise
    (``dist`` is None when the member's own disturbance is used by it alone).
    Tabulating once per batch keeps numpy work (which holds the GIL between
    its calls) out of the threads.
    """
    from heli_cli.sim.compiled import disturbance_table, path_table, stage_times

    n_steps, size = _path_table_bytes(settings)
    if size > SHARED_PATH_LIMIT:
        return [None] * len(members)
    paths: dict[tuple[int, int], list[int]] = {}
    dists: dict[int, list[int]] = {}
    for i, (loop, _) in enumerate(members):
        paths.setdefault((id(loop.reference), id(loop.envelope)), []).append(i)
        dists.setdefault(id(loop.disturbance), []).append(i)
    out: list = [None] * len(members)
    times = index = None
    path_of, dist_of = {}, {}
    for users in paths.values():
        if len(users) > 1:
            if times is None:
                times, index = stage_times(settings.dt, 0, n_steps)
            table = path_table(members[users[0]][0], times)
            path_of.update(dict.fromkeys(users, table))
    if times is not None:
        for users in dists.values():
            if len(users) > 1:
                table = disturbance_table(members[users[0]][0], times)
                dist_of.update(dict.fromkeys(users, table))
    for i, table in path_of.items():
        out[i] = (times, index, table, dist_of.get(i))
    return out


class KeptTables:
    """The whole-horizon tables of the scenario this process simulated last, for the next run of the same scenario.

    A sweep's jobs differ mostly in gains and seeds, not in their reference,
    envelope and disturbance, whose tables are a large share of a run's CPU on the
    compiled kernel (made chunk by chunk for each run otherwise). The batch above
    shares a table between members with the same objects; a worker process gets
    each job's objects anew, so here two scenarios are the same when they pickle
    to the same bytes (the same values; equal values that pickle differently
    only cost a new table) on the same grid (dt, steps). One path table and one
    disturbance table are kept: ~13 MB for a 40 s run at dt = 1 ms, at most
    ``KEPT_PATH_LIMIT`` for the path table. The numbers are
    those of a run that makes its own tables, bit for bit (``tests/sim/test_batch.py``).
    """

    def __init__(self):
        self.grid: tuple | None = None  #: (dt, steps, times, index) of the kept tables
        self.path: tuple = (None, None)  #: (key, table) of the last (reference, envelope)
        self.dist: tuple = (None, None)  #: (key, table) of the last disturbance

    def tables(self, loop: ClosedLoop, settings: SolverSettings):
        """``(times, index, path, dist)`` for ``simulate_compiled(shared=...)``, or None for a horizon whose table
        would exceed ``KEPT_PATH_LIMIT`` (the run then tabulates chunk by chunk, and nothing is kept)."""
        import pickle

        from heli_cli.sim.compiled import disturbance_table, path_table, stage_times

        n_steps, size = _path_table_bytes(settings)
        if size > KEPT_PATH_LIMIT:
            self.grid, self.path, self.dist = None, (None, None), (None, None)
            return None
        if self.grid is None or self.grid[:2] != (settings.dt, n_steps):
            self.grid = (settings.dt, n_steps, *stage_times(settings.dt, 0, n_steps))
            self.path = self.dist = (None, None)
        times, index = self.grid[2:]
        key = pickle.dumps((loop.reference, loop.envelope), protocol=pickle.HIGHEST_PROTOCOL)
        if self.path[0] != key:
            self.path = (None, None)  # the old table goes before the new one is made
            self.path = (key, path_table(loop, times))
        key = pickle.dumps(loop.disturbance, protocol=pickle.HIGHEST_PROTOCOL)
        if self.dist[0] != key:
            self.dist = (None, None)
            self.dist = (key, disturbance_table(loop, times))
        return times, index, self.path[1], self.dist[1]


def iter_batch(members: Sequence[Member], settings: SolverSettings, threads: int | None = None,
               reduce: Callable[[int, Trajectory], object] | None = None) -> Iterator[tuple[int, object]]:
    """Simulate every member with the compiled RK4; yield (index, reduce(index, trajectory)) as they finish.

    ``reduce`` runs in the worker thread (default: keep the Trajectory).
    Order of results is the order of completion; use the index.
    """
    from heli_cli.sim.compiled import simulate_compiled

    threads = default_threads() if threads is None else max(1, int(threads))
    shared = _shared_tables(members, settings)

    def work(i: int):
        loop, s0 = members[i]
        traj = simulate_compiled(loop, s0, settings, shared=shared[i], overlap=False)
        return i, traj if reduce is None else reduce(i, traj)

    if threads == 1:
        for i in range(len(members)):
            yield work(i)
        return
    with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="heli-batch") as pool:
        pending, next_i = set(), 0
        while next_i < len(members) or pending:
            while next_i < len(members) and len(pending) < 2 * threads:
                pending.add(pool.submit(work, next_i))
                next_i += 1
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()
