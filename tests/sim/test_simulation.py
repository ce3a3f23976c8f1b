"""Integrators and run statuses: two integrators agreeing, convergence order, invariants."""

from dataclasses import replace

import numpy as np
import pytest

from heli_cli.sim.integrate import simulate_ivp, simulate_rk4
from heli_cli.sim.simulate import simulate

CROSSING = ['case="1"', "reference=constant", "reference.value=[0,0]", "envelope=constant",
            "envelope.lower=[-0.2,-0.2]", "envelope.upper=[0.2,0.2]", "initial.x1=[0.1,0.1]",
            "saturation.low=[-1,-1]", "saturation.high=[1,1]", "disturbance=pulse",
            "disturbance.amplitude=[20,20]", "disturbance.t_on=0", "disturbance.t_off=1", "sim.T=2"]
# The nominal yaw coupling of the wrong sign, no barrier, no saturation: the loop blows up.
DIVERGING = ['case="2"', "saturation.enabled=false", "controller.nominal.K_oyp=0.0227", "sim.T=3"]


@pytest.mark.parametrize("method", ["rk4", "solve_ivp"])
def test_barrier_crossing_is_a_result_with_data(experiment_for, method):
    exp = experiment_for(*CROSSING)
    traj = simulate(exp.loop, exp.initial_state, replace(exp.solver, method=method))
    assert traj.status == "barrier_crossed"
    assert 0 < traj.t_end < 2.0 and traj.t[-1] == traj.t_end
    assert np.max(np.abs(traj["xi"][-1])) >= 1.0 - 1e-6
    assert np.all(np.abs(traj["xi"][:-1]) < 1.0)
    assert np.all(np.isfinite(traj["x1"]))


@pytest.mark.parametrize("method", ["rk4", "solve_ivp"])
def test_divergence_is_a_result_with_data(experiment_for, method):
    exp = experiment_for(*DIVERGING)
    traj = simulate(exp.loop, exp.initial_state, replace(exp.solver, method=method))
    assert traj.status == "diverged"
    assert 0 < traj.t_end < 3.0 and traj.t.size > 10
    assert np.all(np.isfinite(traj["x1"]))


def test_both_integrators_stop_at_the_same_moment(experiment_for):
    exp = experiment_for(*CROSSING)
    rk = simulate_rk4(exp.loop, exp.initial_state, exp.solver)
    ivp = simulate_ivp(exp.loop, exp.initial_state, replace(exp.solver, ivp_method="DOP853", rtol=1e-10, atol=1e-10))
    assert abs(rk.t_end - ivp.t_end) <= 2 * exp.solver.dt


def test_rk4_is_fourth_order(experiment_for):
    """Error against a fine RK4 run drops about 16x when dt halves.

    On a smooth right-hand side: no barrier (phi z1 has a kink in z1 at 0) and no
    saturation (a kink in u0); with either, order drops to 2 at each kink.
    """
    base = experiment_for('case="2"', "saturation.enabled=false", "sim.T=0.4", "sim.dt=0.004", "sim.log_every=1")
    errors = []
    reference = simulate_rk4(base.loop, base.initial_state, replace(base.solver, dt=0.00025, log_every=16))
    for dt, every in [(0.004, 1), (0.002, 2), (0.001, 4)]:
        traj = simulate_rk4(base.loop, base.initial_state, replace(base.solver, dt=dt, log_every=every))
        errors.append(np.max(np.abs(traj["z1"] - reference["z1"])))
    assert 14 < errors[0] / errors[1] < 18 and 14 < errors[1] / errors[2] < 18


@pytest.mark.slow
def test_rk4_and_solve_ivp_agree_on_case1_over_40s(experiment_for):
    exp = experiment_for('case="1"')
    rk = simulate(exp.loop, exp.initial_state, exp.solver)
    ivp = simulate_ivp(exp.loop, exp.initial_state, replace(exp.solver, ivp_method="DOP853", rtol=1e-10, atol=1e-10))
    assert rk.status == ivp.status == "ok"
    np.testing.assert_allclose(rk.t, ivp.t, atol=1e-12)
    assert np.max(np.abs(rk["z1"] - ivp["z1"])) < 1e-4


def test_dhat_stays_non_negative(experiment_for):
    # Dhat' = Gamma2 (z2' tanh(z2/d0) - eta2 Dhat) and z tanh(z) >= 0: Dhat(0) = 0 keeps Dhat >= 0
    exp = experiment_for('case="1"', "sim.T=3")
    traj = simulate(exp.loop, exp.initial_state, exp.solver)
    assert traj["Dhat"].max() > 0 and traj["Dhat"].min() >= 0.0


def test_zero_adaptation_gain_freezes_weights(experiment_for):
    exp = experiment_for('case="1"', "sim.T=1", "controller.Gamma1=0", "controller.Gamma2=0")
    traj = simulate(exp.loop, exp.initial_state, exp.solver)
    assert np.all(traj["W_norm"] == 0.0) and np.all(traj["Dhat"] == 0.0)


def test_disturbance_scale_zero_equals_no_disturbance(experiment_for):
    a = experiment_for('case="1"', "sim.T=0.5", "disturbance.scale=0")
    b = experiment_for('case="1"', "sim.T=0.5", "disturbance=none")
    ta, tb = (simulate(e.loop, e.initial_state, e.solver) for e in (a, b))
    np.testing.assert_array_equal(ta["x1"], tb["x1"])


def test_record_columns_and_pandas_round_trip(experiment_for):
    from heli_cli.sim.trajectory import AXIS_SIGNALS, SCALAR_SIGNALS, Trajectory

    exp = experiment_for('case="1"', "sim.T=0.2")
    traj = simulate(exp.loop, exp.initial_state, exp.solver)
    frame = traj.to_pandas()
    assert list(frame.columns) == ["t"] + [f"{n}_{i}" for n in AXIS_SIGNALS for i in (1, 2)] + list(SCALAR_SIGNALS)
    assert len(frame) == 21 and frame["t"].iloc[-1] == pytest.approx(0.2)
    back = Trajectory.from_pandas(frame)
    np.testing.assert_array_equal(back["u0"], traj["u0"])
    np.testing.assert_array_equal(traj["u"], np.clip(traj["u0"], -24, 24))
    np.testing.assert_allclose(traj["z1"], traj["x1"] - traj["xd"], atol=1e-15)
    np.testing.assert_allclose(traj["ka"], traj["xd"] - traj["lower"], atol=1e-15)
