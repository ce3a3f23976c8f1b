"""Identification of heli's own plant from closed-loop records with encoder counts and noise.

Stated tolerance: on a 10 s record every torque-per-inertia combination of ``fit.combinations`` within 5 % of
the plant's, the pitch damping within 15 % (its torque is a few per cent of the pitch torques, so the record
holds little of it); a record the fit never saw predicted with a fit above 95 % on both axes.
"""

from __future__ import annotations

import numpy as np
import pytest

from heli_cli.identify.fit import DEFAULT_FIXED, Windows, combinations, fit_percent, output_error, predict, simulate
from heli_cli.model import quanser
from heli_cli.model.plant import PlantParams, acceleration
from tests.identify.records import records

TOLERANCE = {"D_opp/J_pitch": 0.15}
DEFAULT_TOLERANCE = 0.05


def _identified(plant, fixed=None, **kwargs):
    record, validation = records(plant, **kwargs)
    ident = output_error(record, fixed if fixed is not None else {n: getattr(plant, n) for n in DEFAULT_FIXED})
    return ident, validation


def _assert_recovers(plant, ident, validation):
    true, found = combinations(plant), combinations(ident.plant)
    for name, value in true.items():
        assert found[name] == pytest.approx(value, rel=TOLERANCE.get(name, DEFAULT_TOLERANCE)), name
    assert min(ident.fit.values()) > 95
    _, _, fit = predict(ident.plant, validation)
    assert min(fit.values()) > 95, fit
    assert ident.not_identifiable == []


def test_table1_plant_is_recovered_and_predicts_a_second_record():
    plant = PlantParams()
    ident, validation = _identified(plant)
    _assert_recovers(plant, ident, validation)
    assert ident.free == ("J_opp", "D_opp", "D_oyy", "K_opp", "K_opy", "K_oyp", "K_oyy")
    # the equation-error start alone predicts worse than the refined plant
    assert all(ident.start_fit[a] < ident.fit[a] for a in ("pitch", "yaw"))


@pytest.mark.slow
def test_quanser_plant_is_recovered_with_its_mass_and_distance_fixed():
    plant = quanser.plant_params()
    ident, validation = _identified(plant, limits_v=(24.0, 15.0))
    _assert_recovers(plant, ident, validation)


def test_a_wrong_plant_predicts_worse():
    """The fit measures something: Table 1 with the yaw gains swapped predicts the record badly."""
    record, _ = records()
    windows = Windows.of(record, 0.5)
    good = fit_percent(windows.measured[:, 1:], simulate(PlantParams(), windows)[:, 1:])
    wrong = PlantParams().with_overrides(K_oyp=0.0022, K_oyy=-0.0227)
    bad = fit_percent(windows.measured[:, 1:], simulate(wrong, windows)[:, 1:])
    assert bad["yaw"] < good["yaw"] - 20


def test_windowed_simulation_is_the_plant_under_held_voltages():
    """One window's simulation matches a fine RK4 of plant.acceleration with the voltage held over each sample."""
    record, _ = records()
    windows = Windows.of(record, 0.2)
    p = PlantParams()
    simulated = simulate(p, windows)[0]
    x1, x2 = windows.x0[0, :2].copy(), windows.x0[0, 2:].copy()
    fine = [x1.copy()]
    h = windows.dt / 50
    for u in windows.voltages[0]:
        for _ in range(50):
            k1x, k1v = x2, acceleration(p, x1, x2, u, 0 * u)
            k2x, k2v = x2 + h / 2 * k1v, acceleration(p, x1 + h / 2 * k1x, x2 + h / 2 * k1v, u, 0 * u)
            k3x, k3v = x2 + h / 2 * k2v, acceleration(p, x1 + h / 2 * k2x, x2 + h / 2 * k2v, u, 0 * u)
            k4x, k4v = x2 + h * k3v, acceleration(p, x1 + h * k3x, x2 + h * k3v, u, 0 * u)
            x1 = x1 + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            x2 = x2 + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        fine.append(x1.copy())
    np.testing.assert_allclose(simulated, np.array(fine), atol=1e-9)


def test_fit_percent_is_the_normalised_error():
    y = np.column_stack([np.sin(np.linspace(0, 6, 200)), np.cos(np.linspace(0, 6, 200))])
    assert fit_percent(y, y) == {"pitch": 100.0, "yaw": 100.0}
    mean = np.broadcast_to(y.mean(axis=0), y.shape)
    assert fit_percent(y, mean)["pitch"] == pytest.approx(0.0, abs=1e-12)
    half = y + 0.5 * (mean - y)
    assert fit_percent(y, half)["yaw"] == pytest.approx(50.0)
