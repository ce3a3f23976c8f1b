"""Encoder sensors: quantisation, noise by seed, the rate filter, and what the record keeps."""

from __future__ import annotations


import numpy as np
import pytest

from heli_cli.config.build import ConfigError
from heli_cli.model.sensors import EncoderSensors, quantise, rate_filter
from heli_cli.sim.simulate import simulate

ENCODER = ("sim.T=0.3", "controller.sample_time=0.001", "sensors=encoder")


def _run(experiment_for, *overrides):
    ex = experiment_for(*overrides)
    return simulate(ex.loop, ex.initial_state, ex.solver)


def test_quantise_counts_whole_increments():
    q = np.array([2 * np.pi / 4096, 2 * np.pi / 8192])
    a = np.random.default_rng(0).uniform(-3, 3, size=(1000, 2))
    y = quantise(a, q)
    assert np.allclose(y / q, np.round(y / q), atol=1e-9, rtol=0)
    assert np.all(a - y >= 0) and np.all(a - y < q)


def test_measured_angles_are_multiples_of_the_encoder_resolution(experiment_for):
    traj = _run(experiment_for, *ENCODER)
    counts = traj["x1_meas"] / (2 * np.pi / np.array([4096, 8192]))
    assert np.allclose(counts, np.round(counts), atol=1e-6, rtol=0)
    gap = traj["x1"] - traj["x1_meas"]  # held reading vs the true angle: within a count plus the motion over a sample
    assert np.max(np.abs(gap)) < 2 * np.pi / 4096 + 0.01
    assert np.array_equal(traj["z1"], traj["x1"] - traj["xd"])  # errors and metrics on the true output


def test_noise_is_reproducible_by_seed(experiment_for):
    noisy = (*ENCODER, "sensors.noise_std=[0.002,0.002]")
    a = _run(experiment_for, *noisy, "sensors.seed=3")
    b = _run(experiment_for, *noisy, "sensors.seed=3")
    c = _run(experiment_for, *noisy, "sensors.seed=4")
    assert np.array_equal(a["x1_meas"], b["x1_meas"]) and np.array_equal(a["x1"], b["x1"])
    assert not np.array_equal(a["x1_meas"], c["x1_meas"])


def test_rate_filter_is_the_exact_zoh_discretisation():
    from scipy.signal import cont2discrete

    wc = 2 * np.pi * 20.0
    A = np.array([[0.0, 1.0], [-wc**2, -2 * 0.85 * wc]])
    B = np.array([[0.0], [wc**2]])
    for Ts in (0.0005, 0.001, 0.02):
        Ad, Bd, *_ = cont2discrete((A, B, np.eye(2), np.zeros((2, 1))), Ts, method="zoh")
        ad, bd = rate_filter(20.0, 0.85, Ts)
        assert np.allclose(ad, Ad, rtol=1e-10, atol=1e-12) and np.allclose(bd, Bd[:, 0], rtol=1e-10, atol=1e-12)


def test_rate_estimate_of_a_quantised_ramp_is_its_slope():
    sensors = EncoderSensors(np.array([4096, 8192]), np.zeros(2), 0, 20.0, 0.85)
    reader = sensors.reader(0.001)
    slope = np.array([0.7, -1.3])  # [rad/s]
    rates = np.array([reader.read(slope * k * 0.001, None)[1] for k in range(1000)])
    assert np.all(rates[0] == 0.0)  # starts at rest on the first reading
    # the filtered derivative of the count staircase: mean = slope, ripple well below it after ~0.2 s
    assert np.mean(rates[500:], axis=0) == pytest.approx(slope, rel=5e-3)
    assert np.all(np.std(rates[500:], axis=0) < 0.05 * np.abs(slope))


@pytest.mark.parametrize("override,key", [
    ("sensors.counts=[0,8192]", "sensors.counts"),
    ("sensors.rate_cutoff=-5", "sensors.rate_cutoff"),
    ("sensors.rate_damping=0", "sensors.rate_damping"),
    ("sensors.noise_std=[-0.1,0]", "sensors.noise_std"),
    ("sensors.kind=camera", "sensors.kind"),
])
def test_bad_sensor_settings_name_their_key(experiment_for, override, key):
    with pytest.raises(ConfigError) as err:
        experiment_for(*ENCODER, override)
    assert err.value.key == key


def test_recording_holds_measured_and_true_signals_on_the_same_panels(tmp_path):
    from tests.sinks.test_rerun_sink import read_back, series, synthetic_trajectory

    from heli_cli.sinks import rerun_layout as layout
    from heli_cli.sinks.rerun_sink import write_recording

    traj = synthetic_trajectory()
    rng = np.random.default_rng(7)
    traj.signals.update(x1_meas=rng.normal(size=(traj.t.size, 2)), x2_meas=rng.normal(size=(traj.t.size, 2)))
    path = write_recording(tmp_path / "recording.rrd", traj, overrides=["rig=quanser"])
    timed, _ = read_back(path)
    for axis, i, _, _ in layout.AXES:
        np.testing.assert_array_equal(series(timed, f"/tracking/{axis}/measured"), traj["x1_meas"][:, i])
        np.testing.assert_array_equal(series(timed, f"/tracking/{axis}/output"), traj["x1"][:, i])
        np.testing.assert_array_equal(series(timed, f"/rates/{axis}/measured"), traj["x2_meas"][:, i])
        np.testing.assert_array_equal(series(timed, f"/rates/{axis}/true"), traj["x2"][:, i])
