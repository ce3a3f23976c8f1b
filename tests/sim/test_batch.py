"""Batched runs: each member its own plant, controller, disturbance and seed; threads do not change numbers."""

from dataclasses import replace

import numpy as np

from heli_cli.control.rbf import PAPER_BOX, RBFNetwork
from heli_cli.scenario.disturbance import band_limited_noise
from heli_cli.sim.batch import iter_batch
from heli_cli.sim.compiled import simulate_compiled


def members(e):
    loop = e.loop
    gains = replace(loop.controller.gains, c1=np.array([12.0, 14.0]))
    network = RBFNetwork.uniform_in_box(64, 1.5, PAPER_BOX, seed=7)
    return [
        (loop, e.initial_state),
        (replace(loop, plant=replace(loop.plant, M_o=1.3, K_opy=0.02)), e.initial_state),
        (replace(loop, controller=replace(loop.controller, gains=gains, network=network)), e.initial_state),
        (replace(loop, disturbance=band_limited_noise(np.array([0.5, 0.5]), 5.0, 16, seed=3)), e.initial_state),
        (replace(loop, disturbance=band_limited_noise(np.array([0.5, 0.5]), 5.0, 16, seed=4)), e.initial_state * 0.5),
    ]


def test_batch_equals_one_run_per_member_for_one_and_two_threads(experiment_for):
    e = experiment_for('case="1"', "sim.T=0.5")
    ms = members(e)
    alone = [simulate_compiled(loop, s0, e.solver) for loop, s0 in ms]
    for threads in (1, 2):
        batch = dict(iter_batch(ms, e.solver, threads=threads))
        for a, b in zip(alone, (batch[i] for i in range(len(ms)))):
            assert a.status == b.status
            for name in a.signals:
                np.testing.assert_array_equal(a.signals[name], b.signals[name])
    # every member really differs from the first one (its own parameters reach the kernel)
    z1 = [tr["z1"][-1] for tr in alone]
    assert all(not np.allclose(z1[0], z) for z in z1[1:])


def test_iter_batch_streams_reduced_results_by_index(experiment_for):
    e = experiment_for('case="2"', "sim.T=0.2")
    ms = members(e)
    got = dict(iter_batch(ms, e.solver, threads=2, reduce=lambda i, tr: (i, tr.t_end)))
    assert sorted(got) == list(range(len(ms)))
    assert all(v == (i, 0.2) for i, v in got.items())


def test_tables_are_shared_only_between_members_that_share_the_objects(experiment_for):
    from heli_cli.sim.batch import _shared_tables
    from heli_cli.sim.compiled import disturbance_table, path_table

    e = experiment_for('case="1"', "sim.T=0.1")
    ms = members(e)  # 0-2 share the reference, envelope and disturbance; 3 and 4 have their own disturbance
    shared = _shared_tables(ms, e.solver)
    times, index, path, dist = shared[0]
    assert index.shape == (100, 3) and times[index[-1, 2]] == 0.1
    assert all(shared[i][2] is path for i in range(5))
    assert shared[1][3] is dist and shared[2][3] is dist
    assert shared[3][3] is None and shared[4][3] is None
    np.testing.assert_array_equal(path, path_table(ms[4][0], times))
    np.testing.assert_array_equal(dist, disturbance_table(ms[1][0], times))
    assert not np.array_equal(dist, disturbance_table(ms[3][0], times))


def test_kept_tables_serve_an_equal_scenario_and_give_the_numbers_of_a_run_that_makes_its_own(experiment_for):
    """A worker's next job has new objects for the same reference, envelope and disturbance: their tables are
    reused (a sweep over gains and seeds), a changed disturbance or grid gets new ones, and every run's numbers
    are those of a run that tabulates for itself, chunk by chunk, bit for bit."""
    from heli_cli.sim.batch import KEPT_PATH_LIMIT, KeptTables

    kept = KeptTables()
    first = experiment_for('case="1"', "sim.T=0.5", "controller.rbf.seed=1")
    second = experiment_for('case="1"', "sim.T=0.5", "controller.rbf.seed=2", "controller.c1=[12,16]")
    assert first.loop.reference is not second.loop.reference
    a = kept.tables(first.loop, first.solver)
    b = kept.tables(second.loop, second.solver)
    assert b[2] is a[2] and b[3] is a[3]  # the same scenario: the same tables, not made again
    noisy = replace(second.loop, disturbance=band_limited_noise(np.array([0.5, 0.5]), 5.0, 16, seed=3))
    c = kept.tables(noisy, second.solver)
    assert c[2] is a[2] and not np.array_equal(c[3], a[3])  # only the disturbance's table is new
    longer = experiment_for('case="1"', "sim.T=0.6")
    assert kept.tables(longer.loop, longer.solver)[0].size > a[0].size  # another grid: all new
    too_long = experiment_for('case="1"', f"sim.T={KEPT_PATH_LIMIT / (3 * 16 * 8) * 1e-3 * 1.01:.1f}")
    assert kept.tables(too_long.loop, too_long.solver) is None and kept.grid is None  # tabulated in chunks, none kept
    for loop, e, tables in ((first.loop, first, a), (second.loop, second, b), (noisy, second, c)):
        alone = simulate_compiled(loop, e.initial_state, e.solver)  # its own tables, in chunks of n/8 steps
        on_kept = simulate_compiled(loop, e.initial_state, e.solver, shared=tables)
        assert alone.status == on_kept.status == "ok"
        for name in alone.signals:
            np.testing.assert_array_equal(alone.signals[name], on_kept.signals[name])
