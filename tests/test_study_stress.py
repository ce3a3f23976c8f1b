"""The stress scenario (paper disturbance plus a pulse in a shrinking funnel) and the frontier computation."""

import math

import numpy as np
import pytest

from heli_cli.config.build import ConfigError, build_disturbance


def test_paper_plus_pulse_is_the_paper_sinusoid_plus_the_pulse(compose_cfg):
    cfg = compose_cfg("scenario=stress", "disturbance.pulse_magnitude=12.5")
    d = build_disturbance(cfg.disturbance)
    t = np.array([0.0, 5.999, 6.0, 6.5, 6.999, 7.0, 9.0])
    expected = np.stack([1.5 + 0.3 * np.sin(t), 1.8 + 0.9 * np.cos(t)], axis=-1)
    expected[(t >= 6.0) & (t < 7.0), 0] -= 12.5
    np.testing.assert_allclose(d.evaluate(t), expected, atol=1e-12)


def test_stress_scenario_funnel_narrows_to_its_final_width_around_the_reference(experiment_for):
    exp = experiment_for("scenario=stress")
    t = np.array([0.0, 6.0])
    lower, upper, _, _ = exp.loop.envelope.evaluate(t)
    xd, _, _ = exp.loop.reference.evaluate(t)
    width = 0.03 + 0.97 * math.exp(-6.0)
    np.testing.assert_allclose(xd[1] - lower[1], [width, width], rtol=1e-12)
    np.testing.assert_allclose(upper[0] - xd[0], [1.0, 1.0], rtol=1e-12)
    assert exp.solver.horizon == 8.0 and exp.loop.saturation is not None


@pytest.mark.parametrize("override, key", [("disturbance.pulse_magnitude=-1", "disturbance.pulse_magnitude"),
                                           ("disturbance.t_off=5", "disturbance.t_off")])
def test_bad_pulse_settings_name_the_key(experiment_for, override, key):
    with pytest.raises(ConfigError) as err:
        experiment_for("scenario=stress", override)
    assert err.value.key == key
