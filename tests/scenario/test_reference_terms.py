"""Composable references (smooth steps and ramps on any option) and tubes with per-axis, per-side time constants."""

import math

import numpy as np
import pytest

from heli_cli.config.build import ConfigError, build_envelope, build_reference
from heli_cli.config.compose import compose_config

STEP = "reference.steps=[{height:[0.3,-0.2],start:12,duration:2}]"
RAMP = "reference.ramps=[{rate:[0.1,0.05],start:2,duration:3,rise:0.5}]"


def reference_for(*overrides):
    return build_reference(compose_config(*overrides).reference)


def test_step_and_ramp_values_by_hand():
    ref = reference_for("reference=constant", "reference.value=[0,0]", STEP, RAMP)
    xd, xd_dot, xd_ddot = ref.evaluate(np.array([1.0, 2.25, 3.0, 6.0, 13.0, 20.0]))
    # ramp: rate 0 before 2 s; half way up the rise (s = 1/2) the value is rise s^4 (5/2 - 3 s + s^2) rate
    np.testing.assert_allclose(xd[:, 0], [0, 0.1 * 0.5 * 0.0625 * 1.25, 0.1 * (1.0 - 0.25), 0.3, 0.3 + 0.15, 0.6], atol=1e-15)
    np.testing.assert_allclose(xd_dot[:, 0], [0, 0.05, 0.1, 0, 0.3 * 30 * 0.0625 / 2, 0], atol=1e-15)
    np.testing.assert_allclose(xd[:, 1], [0, 0.05 * 0.5 * 0.0625 * 1.25, 0.05 * 0.75, 0.15, 0.15 - 0.1, -0.05], atol=1e-15)
    np.testing.assert_allclose(xd_ddot[[0, 2, 3, 4, 5]], 0.0, atol=1e-15)  # flat rate, and the step's midpoint
    assert xd_ddot[1, 0] == pytest.approx(0.1 * 30 * 0.25 * 0.25 / 0.5)


@pytest.mark.parametrize("base", ["paper", "constant", "multisine", "smooth_step"])
def test_derivatives_match_finite_differences(base):
    ref = reference_for(f"reference={base}", STEP, RAMP, "reference.ramps=[{rate:[-0.2,0.1],start:4,duration:0,rise:1}]")
    t = np.linspace(0.0, 20.0, 4001)
    h = 1e-6
    v = lambda tt: ref.evaluate(tt)[0]
    d = lambda tt: ref.evaluate(tt)[1]
    _, first, second = ref.evaluate(t)
    np.testing.assert_allclose((v(t + h) - v(t - h)) / (2 * h), first, atol=1e-8)
    np.testing.assert_allclose((d(t + h) - d(t - h)) / (2 * h), second, atol=5e-6)  # the third derivative jumps at the knots: error ~ h |jump| / 4


def test_terms_add_to_the_option():
    t = np.linspace(0, 20, 801)
    base, step = reference_for("reference=paper"), reference_for("reference=constant", "reference.value=[0,0]", STEP)
    both = reference_for("reference=paper", STEP)
    for a, b, c in zip(both.evaluate(t), base.evaluate(t), step.evaluate(t)):
        np.testing.assert_allclose(a, b + c, atol=1e-15)
    np.testing.assert_array_equal(reference_for("reference=paper", "reference.steps=[]").evaluate(t)[0], base.evaluate(t)[0])


def test_tube_time_constants_per_axis_and_side():
    cfg = compose_config("reference=constant", "reference.value=[0,0]", "envelope=tube", "envelope.lower_width=[1,1]",
                         "envelope.upper_width=[2,2]", "envelope.final_lower_width=[0.1,0.2]",
                         "envelope.final_upper_width=[0.5,0.5]", "envelope.tau=3", "envelope.tau_lower=[1,2]")
    env = build_envelope(cfg.envelope, build_reference(cfg.reference))
    lower, upper, lower_dot, upper_dot = env.evaluate(np.array([2.0]))
    np.testing.assert_allclose(lower[0], [-(0.1 + 0.9 * math.exp(-2)), -(0.2 + 0.8 * math.exp(-1))], rtol=1e-14)
    np.testing.assert_allclose(upper[0], 0.5 + 1.5 * math.exp(-2 / 3), rtol=1e-14)
    np.testing.assert_allclose(lower_dot[0], [0.9 * math.exp(-2), 0.4 * math.exp(-1)], rtol=1e-14)
    np.testing.assert_allclose(upper_dot[0], -0.5 * math.exp(-2 / 3), rtol=1e-14)


def test_stress_tube_unchanged_bit_for_bit():
    from heli_cli.scenario.envelope import Tube

    cfg = compose_config("scenario=stress")
    ref = build_reference(cfg.reference)
    env = build_envelope(cfg.envelope, ref)
    old = Tube(ref, np.ones(2), np.ones(2), np.full(2, 0.03), np.full(2, 0.03), 1.0)  # the scalar-tau tube
    t = np.arange(0, 8001) * 1e-3
    for a, b in zip(env.evaluate(t), old.evaluate(t)):
        np.testing.assert_array_equal(a, b)


def test_compiled_equals_numpy_with_terms_and_a_per_side_tube(experiment_for):
    from heli_cli.sim.compiled import simulate_compiled
    from heli_cli.sim.integrate import simulate_rk4
    from tests.sim.test_compiled import assert_same

    e = experiment_for("reference.steps=[{height:[0.1,-0.1],start:0.1,duration:0.3}]",
                       "reference.ramps=[{rate:[0.2,0],start:0.2,duration:0.2,rise:0.1}]", "envelope=tube",
                       "envelope.final_lower_width=[0.6,0.7]", "envelope.tau=1", "envelope.tau_upper=[0.5,2]",
                       "envelope.final_upper_width=[0.8,0.9]", "sim.T=0.5")
    assert_same(simulate_compiled(e.loop, e.initial_state, e.solver), simulate_rk4(e.loop, e.initial_state, e.solver))


@pytest.mark.parametrize("override,key", [
    ("reference.steps=[{height:[1,0],duration:0}]", "reference.steps[0].duration"),
    ("reference.ramps=[{rate:[1,0],rise:0}]", "reference.ramps[0].rise"),
    ("reference.steps=[{height:[1]}]", "reference.steps[0].height"),
])
def test_bad_terms_name_their_key(override, key):
    with pytest.raises(ConfigError) as err:
        reference_for(override)
    assert err.value.key == key
