"""Envelope, barrier and saturation metrics from every integration step, crossings located within the step."""

import math

import numpy as np
import pytest

from heli_cli.metrics.core import compute_metrics
from heli_cli.sim.step_metrics import StepReducer
from heli_cli.sim.compiled import simulate_compiled
from heli_cli.sim.integrate import simulate_rk4
from heli_cli.sim.simulate import simulate


def assert_same_metrics(a, b, tol):
    assert set(a) == set(b)
    for key, value in a.items():
        if isinstance(value, float):
            assert value == pytest.approx(b[key], abs=tol, rel=0, nan_ok=True), key
        else:
            assert value == b[key], key


def sinusoid_leaving_for(duration, omega=2.0, amplitude=0.5):
    """Overrides: x_d = A sin(omega t) above the constant upper bound c for exactly ``duration`` [s] per hump,
    c = A sin((pi - duration omega)/2); a computed-torque PD with the exact model tracks it to ~1e-12 rad."""
    c = amplitude * math.sin((math.pi - duration * omega) / 2)
    return ["controller=pd", "disturbance=none", "saturation.enabled=false", "reference.offset=[0,0]",
            f"reference.amplitude=[{amplitude},0]", f"reference.omega=[{omega},1]", "reference.phase=[0,0]",
            "envelope=constant", f"envelope.upper=[{c!r},1]", "envelope.lower=[-1,-1]", "initial.x1=[0,0]",
            f"initial.x2=[{amplitude * omega},0]", "sim.T=1.2", "sim.dt=0.001", "sim.log_every=10"]


def test_time_outside_to_a_tenth_of_a_millisecond_on_a_one_millisecond_step(experiment_for):
    e = experiment_for(*sinusoid_leaving_for(0.1234))
    traj = simulate(e.loop, e.initial_state, e.solver)
    assert traj.t[1] == pytest.approx(0.01)  # the output grid is 10 ms
    m = compute_metrics(traj)
    assert m["time_outside_1"] == pytest.approx(0.1234, abs=1e-4)
    assert m["violations_1"] == 1 and m["time_outside_2"] == 0.0
    assert m["min_margin_upper_1"] < 0 and m["metrics_dt"] == 0.001
    assert m["envelope_truncated"] is False and math.isnan(m["barrier_crossing_axis"])
    traj.info.clear()  # the same run measured on the 10 ms output grid only: 10 ms resolution
    assert abs(compute_metrics(traj)["time_outside_1"] - 0.1234) > 1e-3


def test_reducer_by_hand_crossings_saturation_and_chunks():
    # margin 1 - t on axis 1 (leaves at t = 1), u0 = 30 - 10 t on axis 1 (saturated at 24 V until t = 0.6)
    t = np.arange(0, 2.0001, 0.25)
    rows = np.zeros((t.size, 8))
    rows[:, 0], rows[:, 1], rows[:, 2:4] = 1.0 - t, 1.0, 1.0
    rows[:, 4] = t / 3
    rows[:, 6], rows[:, 7] = 30.0 - 10.0 * t, 0.0
    whole = StepReducer(0.25, [-24, -24], [24, 24])
    whole.add(t, rows)
    parts = StepReducer(0.25, [-24, -24], [24, 24])
    for sl in (slice(0, 3), slice(3, 4), slice(4, None)):
        parts.add(t[sl], rows[sl])
    for r in (whole.result(), parts.result()):
        np.testing.assert_allclose(r.time_outside, [1.0, 0.0], atol=1e-15)  # on the bound at t = 1 counts as outside
        np.testing.assert_array_equal(r.violations, [1, 0])
        np.testing.assert_allclose(r.saturated_time, [0.6, 0.0], atol=1e-14)
        np.testing.assert_allclose(r.last_saturated[0], 0.6, atol=1e-14)
        assert math.isnan(r.last_saturated[1]) and r.span == 2.0
        np.testing.assert_allclose(r.min_margin_lower, [-1.0, 1.0])
        assert r.crossing is None


def test_barrier_crossing_is_located_named_and_marked(experiment_for):
    over = ('case="3"', "disturbance=pulse", "disturbance.amplitude=[400,400]", "disturbance.t_on=0.2", "sim.T=0.5")
    found = {}
    for dt in (1e-3, 1e-4):
        e = experiment_for(*over, f"sim.dt={dt}", "sim.log_every=7")
        m = compute_metrics(simulate(e.loop, e.initial_state, e.solver))
        assert m["status"] == "barrier_crossed" and m["envelope_truncated"] is True
        assert m["t_end"] - dt < m["barrier_crossing_time"] <= m["t_end"]
        assert (m["barrier_crossing_axis"], m["barrier_crossing_side"]) == (2.0, 1.0)  # yaw, upper bound
        assert m["max_abs_xi_2"] >= 1.0 and m["min_margin_upper_2"] <= 0
        found[dt] = m["barrier_crossing_time"]
    assert found[1e-3] == pytest.approx(found[1e-4], abs=5e-4)  # a tenth of the step agrees within half a step


def test_compiled_and_numpy_step_metrics_agree(experiment_for):
    e = experiment_for('case="2"', "envelope=tube", "envelope.lower_width=[0.3,0.3]", "envelope.upper_width=[0.3,0.3]",
                       "sim.T=1", "sim.log_every=7")
    a, b = compute_metrics(simulate_compiled(e.loop, e.initial_state, e.solver)), compute_metrics(simulate_rk4(e.loop, e.initial_state, e.solver))
    assert a["violations_1"] >= 1 and 0 < a["time_outside_2"] < 1 and 0 < a["saturated_fraction_1"] < 1
    assert_same_metrics(a, b, 1e-9)


def test_compiled_chunks_give_the_same_step_metrics(experiment_for):
    e = experiment_for('case="2"', "envelope=tube", "envelope.lower_width=[0.3,0.3]", "envelope.upper_width=[0.3,0.3]",
                       "sim.T=1")
    one = compute_metrics(simulate_compiled(e.loop, e.initial_state, e.solver, chunk_steps=10_000, overlap=False))
    many = compute_metrics(simulate_compiled(e.loop, e.initial_state, e.solver, chunk_steps=70, overlap=False))
    assert_same_metrics(one, many, 1e-12)


def test_the_table_marks_a_crossed_run_as_truncated(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from heli_cli.cli.app import app
    from heli_cli.tables.collect import collect

    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", "-m", 'case="3"', "disturbance=pulse", "disturbance.amplitude=[0,0],[400,400]",
                                      "disturbance.t_on=0.2", "sim.T=0.4", "rerun.enabled=false"])
    assert result.exit_code == 0, result.output
    table = collect([tmp_path / "outputs"]).sort_values("status", key=lambda s: s != "ok")
    assert table["status"].tolist() == ["ok", "barrier_crossed"]
    assert table["envelope_truncated"].tolist() == [False, True]
    assert math.isnan(table["barrier_crossing_axis"].iloc[0]) and table["barrier_crossing_axis"].iloc[1] == 2  # yaw
    assert math.isnan(table["barrier_crossing_side"].iloc[0]) and table["barrier_crossing_side"].iloc[1] == 1  # upper
