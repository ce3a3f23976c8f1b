"""The compiled RK4 gives the numpy reference's numbers: every recorded signal, status and stop step."""

from dataclasses import replace

import numpy as np
import pytest

from heli_cli.sim.compiled import simulate_compiled
from heli_cli.sim.integrate import simulate_rk4
from heli_cli.sim.simulate import simulate

TOL = 1e-9


def assert_same(a, b):
    assert a.status == b.status
    assert a.t_end == pytest.approx(b.t_end, abs=1e-12)
    assert a.t.shape == b.t.shape
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=1e-12)
    assert set(a.signals) == set(b.signals)
    for name in a.signals:
        assert a.signals[name].shape == b.signals[name].shape, name
        both_nan = np.isnan(a.signals[name]) & np.isnan(b.signals[name])
        diff = np.where(both_nan, 0.0, np.abs(a.signals[name] - b.signals[name]))
        assert np.max(diff) < TOL, f"{name}: {np.max(diff):.3g}"


@pytest.mark.parametrize("case", ["1", "2", "3"])
def test_every_signal_matches_numpy_on_the_paper_cases(experiment_for, case):
    e = experiment_for(f'case="{case}"', "sim.T=2")
    a = simulate_compiled(e.loop, e.initial_state, e.solver)
    b = simulate_rk4(e.loop, e.initial_state, e.solver)
    assert a.status == "ok" and a.t.size == 201
    assert_same(a, b)


def test_barrier_crossing_stops_at_the_same_step_with_a_discontinuous_disturbance(experiment_for):
    # a 400 rad/s^2 pulse from t = 0.2 s (a grid time, where stage times round differently) pushes
    # Case 3 (barrier, no saturation handling) out of its envelope
    e = experiment_for('case="3"', "disturbance=pulse", "disturbance.amplitude=[400,400]",
                       "disturbance.t_on=0.2", "sim.T=0.497", "sim.log_every=7")
    a = simulate_compiled(e.loop, e.initial_state, e.solver)
    b = simulate_rk4(e.loop, e.initial_state, e.solver)
    assert a.status == "barrier_crossed"
    assert 0.2 < a.t_end < 0.5
    assert_same(a, b)


def test_divergence_stops_at_the_same_step(experiment_for):
    e = experiment_for('case="1"', "sim.T=1", "sim.divergence_threshold=1.5")
    a = simulate_compiled(e.loop, e.initial_state, e.solver)
    b = simulate_rk4(e.loop, e.initial_state, e.solver)
    assert a.status == "diverged" and a.t_end < 1.0
    assert_same(a, b)


def test_initial_state_beyond_the_threshold_is_diverged_at_t0(experiment_for):
    e = experiment_for('case="2"', "sim.T=0.2")
    s0 = e.initial_state.copy()
    s0[4] = 1e7  # a weight above sim.divergence_threshold
    with np.errstate(all="ignore"):
        a = simulate_compiled(e.loop, s0, e.solver)
        b = simulate_rk4(e.loop, s0, e.solver)
    assert a.status == b.status == "diverged"
    assert a.t_end == 0.0 and a.t.size == 1
    assert_same(a, b)


def test_chunking_does_not_change_the_result(experiment_for):
    e = experiment_for('case="1"', "sim.T=1")
    whole = simulate_compiled(e.loop, e.initial_state, e.solver)
    chunked = simulate_compiled(e.loop, e.initial_state, e.solver, chunk_steps=30)
    for name in whole.signals:
        np.testing.assert_array_equal(whole.signals[name], chunked.signals[name])


def test_backend_dispatch(experiment_for):
    e = experiment_for('case="1"', "sim.T=0.3", "sim.backend=numpy")
    assert e.solver.backend == "numpy"
    ref = simulate(e.loop, e.initial_state, e.solver)
    fast = simulate(e.loop, e.initial_state, replace(e.solver, backend="numba"))
    assert_same(fast, ref)
    assert experiment_for('case="1"').solver.backend == "numba"


def test_overflow_to_non_finite_is_diverged_at_the_same_step(experiment_for):
    # without a threshold, a huge yaw rate overflows x22^2 in (1) at once: the kernel's
    # branch-free finiteness test must stop where the numpy path stops
    e = experiment_for('case="1"', "sim.T=0.2", "sim.log_every=1")
    solver = replace(e.solver, divergence_threshold=np.inf)
    s0 = e.initial_state.copy()
    s0[3] = 1e200
    with np.errstate(all="ignore"):
        a = simulate_compiled(e.loop, s0, solver)
        b = simulate_rk4(e.loop, s0, solver)
    assert a.status == b.status == "diverged"
    assert 0.0 < a.t_end < 0.2
    assert a.t_end == pytest.approx(b.t_end, abs=1e-12)
    assert a.t.shape == b.t.shape
    # the recorded values reach 1e300 and inf: same states up to a relative 1e-9
    np.testing.assert_allclose(a["x1"], b["x1"], rtol=1e-9)
    np.testing.assert_allclose(a["x2"], b["x2"], rtol=1e-9)


def test_kernel_cache_state_is_known_after_a_run(experiment_for):
    from heli_cli.sim.compiled import kernel_is_cached, simulate_compiled

    exp = experiment_for('case="1"', "sim.T=0.01")
    simulate_compiled(exp.loop, exp.initial_state, exp.solver)
    assert kernel_is_cached() is True  # cache=True wrote (or had) the index file


def test_the_kernels_exp_is_accurate_over_the_range_it_is_used_on():
    # compiled like the kernel's node loop (same fast-math flags, so the same reassociation and vectorisation)
    from numba import njit

    from heli_cli.sim.compiled import _FM, _exp_nonpositive

    @njit(fastmath=_FM)
    def exp_all(x):
        out = np.empty_like(x)
        for i in range(x.size):
            out[i] = _exp_nonpositive(x[i])
        return out

    rng = np.random.default_rng(1)
    x = np.concatenate([-rng.uniform(0.0, 1.0, 20_000), -rng.uniform(0.0, 708.0, 20_000), [0.0, -1e-300, -708.0]])
    rel = np.abs(exp_all(x) - np.exp(x)) / np.exp(x)
    # 2 ulp, plus |n| times the rounding of ln 2 (reassociation may merge the two parts of ln 2)
    assert np.all(rel <= 2 * np.finfo(float).eps + 3.3e-17 * np.abs(x) / np.log(2))
    assert np.all(exp_all(np.array([-708.5, -1e4, -np.inf])) == exp_all(np.array([-708.0]))[0])
