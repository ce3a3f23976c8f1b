"""Metrics on synthetic trajectories whose values are known in closed form."""

import numpy as np
import pytest

from heli_cli.metrics.core import compute_metrics, settling_time, time_outside, violation_count
from heli_cli.sim.trajectory import AXIS_SIGNALS, Trajectory


def synthetic(t, z1, lower=None, upper=None, u0=None, u=None):
    n = t.size
    zeros = np.zeros((n, 2))
    sig = {name: zeros.copy() for name in AXIS_SIGNALS}
    sig["z1"] = z1
    sig["x1"] = z1  # x_d = 0
    sig["lower"] = np.full((n, 2), -1.0) if lower is None else lower
    sig["upper"] = np.full((n, 2), 1.0) if upper is None else upper
    sig["u0"] = zeros if u0 is None else u0
    sig["u"] = sig["u0"] if u is None else u
    sig.update(W_norm=np.linspace(0, 2, n), Dhat=np.linspace(1, 0, n), V2=np.zeros(n))
    return Trajectory(t, sig, "ok", float(t[-1]))


def test_constant_error_integrals():
    t = np.linspace(0, 10, 1001)
    z1 = np.column_stack([np.full(t.size, 0.2), np.full(t.size, -0.1)])
    m = compute_metrics(synthetic(t, z1))
    assert m["rmse_z1_1"] == pytest.approx(0.2) and m["rmse_z1_2"] == pytest.approx(0.1)
    assert m["iae_z1_1"] == pytest.approx(2.0) and m["iae_z1_2"] == pytest.approx(1.0)
    assert m["itae_z1_1"] == pytest.approx(0.2 * 50.0)  # 0.2 * T^2 / 2
    assert m["W_norm_peak"] == 2.0 and m["W_norm_final"] == 2.0 and m["Dhat_peak"] == 1.0 and m["Dhat_final"] == 0.0


def test_linear_error_rmse():
    t = np.linspace(0, 1, 10001)
    z1 = np.column_stack([t, 2 * t])
    m = compute_metrics(synthetic(t, z1))
    assert m["rmse_z1_1"] == pytest.approx(np.sqrt(1 / 3), rel=1e-6)
    assert m["max_abs_z1_2"] == pytest.approx(2.0)


def test_envelope_violations_count_and_time():
    t = np.arange(0, 10.001, 0.01)
    z = np.zeros((t.size, 2))
    # axis 1 outside on [2, 3) and [5, 5.5): two excursions, 1.5 s
    z[(t >= 2) & (t < 3 - 1e-9), 0] = 1.5
    z[(t >= 5) & (t < 5.5 - 1e-9), 0] = -1.2
    m = compute_metrics(synthetic(t, z))
    assert m["violations_1"] == 2 and m["violations_2"] == 0
    assert m["time_outside_1"] == pytest.approx(1.5, abs=0.011)
    assert m["min_margin_upper_1"] == pytest.approx(-0.5) and m["min_margin_lower_1"] == pytest.approx(-0.2)
    assert m["time_outside_2"] == 0.0 and m["min_margin_lower_2"] == pytest.approx(1.0)


def test_settling_time():
    t = np.linspace(0, 10, 1001)
    z = np.column_stack([np.exp(-t), np.ones_like(t)])
    st = settling_time(t, z, tol=0.05)
    assert st[0] == pytest.approx(np.log(20), abs=0.011)
    assert np.isnan(st[1])


def test_saturation_fraction_and_input_metrics():
    t = np.linspace(0, 4, 401)
    u0 = np.column_stack([np.where(t < 1, 50.0, 10.0), np.full(t.size, 5.0)])
    u = np.clip(u0, -24, 24)
    m = compute_metrics(synthetic(t, np.zeros((t.size, 2)), u0=u0, u=u))
    assert m["saturated_fraction_1"] == pytest.approx(0.25, abs=0.011)
    assert m["saturated_fraction_2"] == 0.0
    assert m["max_abs_u0_1"] == 50.0 and m["max_abs_u_1"] == 24.0
    assert m["total_variation_u_1"] == pytest.approx(14.0)
    assert m["control_energy_2"] == pytest.approx(25 * 4)


def test_helpers_on_edges():
    outside = np.array([[True, False], [True, False], [False, True], [True, True]])
    np.testing.assert_array_equal(violation_count(outside), [2, 1])
    np.testing.assert_allclose(time_outside(np.array([0.0, 1.0, 2.0, 3.0]), outside), [2.0, 1.0])
