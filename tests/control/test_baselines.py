"""Classical baselines: closed forms they must satisfy on the nominal plant."""

import numpy as np
import pytest

from heli_cli.control.baselines import linearise
from heli_cli.model.plant import PlantParams, input_matrix
from heli_cli.sim.simulate import simulate

#: solve_ivp (RK45, rtol 1e-6, atol 1e-8): the closed loop is smooth here, so a few hundred adaptive steps give what
#: the numpy RK4's 6000 fixed ones give (~0.3 s instead of ~6 s per controller); the d/kp test below keeps PD on RK4
NOMINAL = ["disturbance=none", "reference=constant", "reference.value=[0.3,0.5]", "sim.T=6", "sim=ivp"]


@pytest.mark.parametrize("controller", ["pd", "lqr"])
def test_tracks_a_constant_reference_on_the_nominal_plant(experiment_for, controller):
    exp = experiment_for(f"controller={controller}", *NOMINAL)
    assert exp.solver.method == "solve_ivp"
    traj = simulate(exp.loop, exp.initial_state, exp.solver)
    late = traj.t >= 5.0
    assert traj.status == "ok"
    assert np.max(np.abs(traj["z1"][late])) < 1e-6
    assert np.all(np.abs(traj["u"]) <= 24.0)


def test_pd_steady_error_under_a_constant_disturbance_is_d_over_kp(experiment_for):
    # z1'' + kd z1' + kp z1 = d on the nominal plant: z1 -> d / kp (within ~1e-9 at 4.5 s, the e^(-5 t) of kd = 10, kp = 25)
    exp = experiment_for("controller=pd", "disturbance=pulse", "disturbance.amplitude=[1.0,0.5]", "disturbance.t_on=0",
                         "disturbance.t_off=inf", "reference=constant", "reference.value=[0.3,0.5]", "sim.T=4.5")
    traj = simulate(exp.loop, exp.initial_state, exp.solver)
    np.testing.assert_allclose(traj["z1"][-1], [1.0 / 25, 0.5 / 25], atol=1e-6)


def test_linearisation_at_level_rest_matches_hand_derivatives():
    p = PlantParams()
    A, B, u_trim = linearise(p, 0.0)
    ml2 = p.M_o * p.l_o**2
    np.testing.assert_allclose(A[:2], [[0, 0, 1, 0], [0, 0, 0, 1]], atol=1e-9)
    # d(theta'')/d(theta) = M g l sin(0) / J = 0, friction on the rate diagonals
    np.testing.assert_allclose(A[2], [0, 0, -p.D_opp / (p.J_opp + ml2), 0], atol=1e-8)
    np.testing.assert_allclose(A[3], [0, 0, 0, -p.D_oyy / (p.J_oyy + ml2)], atol=1e-8)
    np.testing.assert_allclose(B[2:], input_matrix(p, np.zeros(2)), rtol=1e-8)
    # the trim input balances gravity with no yaw torque
    assert (input_matrix(p, np.zeros(2)) @ u_trim)[0] == pytest.approx(p.M_o * p.g_o * p.l_o / (p.J_opp + ml2))


def test_lqr_gain_stabilises_the_linearisation(experiment_for):
    exp = experiment_for("controller=lqr")
    A, B, _ = linearise(exp.loop.controller.nominal, 0.0)
    assert np.all(np.linalg.eigvals(A - B @ exp.loop.controller.K).real < 0)
