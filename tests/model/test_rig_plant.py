"""plant=quanser: the manufacturer's numbers, and its open loop against hand computations."""

from __future__ import annotations

import numpy as np
import pytest

from heli_cli.model import quanser
from heli_cli.model.plant import PlantParams, acceleration
from heli_cli.sim.integrate import rk4_step
from heli_cli.sim.simulate import simulate
from tests.model.hover import hover_voltage, level_inputs_for_yaw_voltage, steady_yaw_rate, yaw_time_constant

#: Table 2 of the Quanser 2DOF Helicopter user manual (rounded as printed there): an independent check
#: of the derivation from the setup script's primitive numbers.
MANUAL = {"K_opp": (0.204, 1e-3), "K_oyy": (0.072, 1e-3), "K_opy": (0.0068, 1e-4), "K_oyp": (0.0219, 1e-4),
          "D_opp": (0.800, 1e-3), "D_oyy": (0.318, 1e-3), "M_o": (1.3872, 1e-4), "l_o": (0.186, 1e-3),
          "J_opp": (0.0384, 1e-4), "J_oyy": (0.0432, 1e-4)}


def test_derivation_matches_the_manuals_rounded_table():
    p = quanser.plant_params()
    for name, (value, half_digit) in MANUAL.items():
        assert abs(getattr(p, name) - value) <= half_digit / 2 + 1e-12, name


def test_plant_quanser_config_holds_the_derived_values(compose_cfg):
    cfg = compose_cfg("plant=quanser")
    derived = quanser.plant_params()
    for name in PlantParams.names():
        assert cfg.plant[name] == pytest.approx(getattr(derived, name), rel=2e-6), name


def _open_loop(p, u, x0, T, dt=1e-3):
    s = np.array(x0, dtype=float)
    f = lambda t, s: np.concatenate([s[2:], acceleration(p, s[:2], s[2:], u, np.zeros(2))])
    out = [s]
    for k in range(int(round(T / dt))):
        s = rk4_step(f, k * dt, s, dt)
        out.append(s)
    return np.array(out)


def test_hover_voltage_holds_pitch_level():
    p = quanser.plant_params()
    u = hover_voltage(p)
    # hand computation: M g l = 1.3872 * 9.81 * 0.18567 = 2.5267 N m, det = K_pp K_yy - K_py K_yp
    mgl = 1.3872 * 9.81 * 0.18567013
    det = 0.20413345 * 0.07198805 - 0.0068125 * 0.02192771
    assert u == pytest.approx([mgl * 0.07198805 / det, -mgl * 0.02192771 / det], rel=1e-6)
    assert abs(u[0]) < quanser.AMPLIFIER_LIMITS[0] and abs(u[1]) < quanser.AMPLIFIER_LIMITS[1]
    states = _open_loop(p, u, [0.0, 0.3, 0.0, 0.0], T=2.0)
    assert np.max(np.abs(states[:, [0, 2, 3]])) < 1e-10  # level, at rest
    # 0.5 V less on the pitch rotor: the nose drops
    assert _open_loop(p, u - [0.5, 0.0], [0.0, 0.0, 0.0, 0.0], T=0.5)[-1, 0] < -0.01


def test_constant_yaw_voltage_gives_the_hand_computed_steady_yaw_rate():
    p = quanser.plant_params()
    u = level_inputs_for_yaw_voltage(p, 2.0)
    rate = steady_yaw_rate(p, u)
    tau = yaw_time_constant(p)
    # hand numbers: tau = (0.04315 + 1.3872 * 0.18567^2) / 0.318 = 0.2861 s
    assert tau == pytest.approx((0.0431517 + 1.3872 * 0.1856701**2) / 0.318, rel=1e-5)
    states = _open_loop(p, u, [0.0, 0.0, 0.0, 0.0], T=3.0)
    t = np.arange(states.shape[0]) * 1e-3
    assert np.max(np.abs(states[:, 0])) < 1e-10  # pitch stays level while yawing
    assert states[:, 3] == pytest.approx(rate * (1 - np.exp(-t / tau)), abs=1e-9)
    assert rate > 0 and states[-1, 3] == pytest.approx(rate, rel=3e-4)


def test_closed_loop_on_the_rig_applies_the_hover_voltage(experiment_for):
    ex = experiment_for("plant=quanser", "controller=pd", "reference=constant", "reference.value=[0.0,0.0]",
                        "disturbance=none", "initial.x1=[0.0,0.0]", "sim.T=0.2", "saturation.low=[-24,-15]",
                        "saturation.high=[24,15]")
    traj = simulate(ex.loop, ex.initial_state, ex.solver)
    hover = hover_voltage(ex.loop.plant)  # the yaml values (7 digits)
    assert np.max(np.abs(traj["u"] - hover)) < 1e-9
    assert np.max(np.abs(traj["x1"])) < 1e-12
