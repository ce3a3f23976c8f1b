"""Long horizons run in bounded memory: chunks of steps, only the output grid is kept."""

import tracemalloc

import numpy as np

from heli_cli.sim.compiled import simulate_compiled


def test_memory_is_bounded_by_the_output_grid_not_the_steps(experiment_for):
    # 20 s at 1 ms: holding every state would take 20_000 x 133 x 8 B = 21 MB
    e = experiment_for('case="1"', "sim.T=20", "sim.log_every=1000")
    simulate_compiled(e.loop, e.initial_state, e.solver, chunk_steps=1000)  # compile / load outside the trace
    tracemalloc.start()
    traj = simulate_compiled(e.loop, e.initial_state, e.solver, chunk_steps=1000)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert traj.status == "ok" and traj.t.size == 21
    np.testing.assert_allclose(traj.t, np.arange(21.0))
    assert peak < 3 * 2**20, f"peak {peak / 2**20:.1f} MB"


def test_decimated_output_equals_the_full_output_subsampled(experiment_for):
    fine = experiment_for('case="1"', "sim.T=1", "sim.log_every=1")
    coarse = experiment_for('case="1"', "sim.T=1", "sim.log_every=50")
    a = simulate_compiled(fine.loop, fine.initial_state, fine.solver)
    b = simulate_compiled(coarse.loop, coarse.initial_state, coarse.solver)
    assert b.t.size == 21
    for name in ("x1", "x2", "u", "W_norm", "Dhat"):
        np.testing.assert_allclose(a.signals[name][::50], b.signals[name], rtol=0, atol=1e-12)
