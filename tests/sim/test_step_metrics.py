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
    over = ('case="3"', "disturbance=pulse", "disturbance.amplitude=[400,400]", "disturbance.t_on=0.2", "sim.T=0.497")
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
                       "sim.T=0.994", "sim.log_every=7")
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


STEP_FIELDS = ("time_outside", "violations", "min_margin_lower", "min_margin_upper", "max_abs_xi", "saturated_time",
               "last_saturated", "span", "dt")


def assert_same_steps(a, b, tol):
    """Two runs' step metrics: counts and crossing axis/side exactly, the rest within tol [s, rad, -]."""
    sa, sb = a.info["step_metrics"], b.info["step_metrics"]
    np.testing.assert_array_equal(sa.violations, sb.violations)
    for name in STEP_FIELDS:
        np.testing.assert_allclose(getattr(sa, name), getattr(sb, name), rtol=0, atol=tol, err_msg=name)
    assert (sa.crossing is None) == (sb.crossing is None)
    if sa.crossing is not None:
        assert sa.crossing[1:] == sb.crossing[1:]
        assert sa.crossing[0] == pytest.approx(sb.crossing[0], abs=tol, rel=0)


def hand_samples():
    """Step samples with every kind of event: margins crossing 0 between steps and landing on 0 at a step,
    u0 entering and leaving saturation (limits -1..1), xi through 1, a NaN xi; 1 ms steps."""
    t = np.arange(400) * 1e-3
    rows = np.empty((t.size, 8))
    rows[:, 0] = np.sin(40 * t) + 0.3            # lower margin, pitch: out ~3 times
    rows[:, 1] = np.where(t < 0.2, 1.0, 0.0)      # lower margin, yaw: on the bound from a step on
    rows[:, 2] = 0.5 - t                          # upper margin, pitch
    rows[:, 3] = np.cos(25 * t) + 0.9
    rows[:, 4], rows[:, 5] = 3 * t, -np.sin(30 * t)
    rows[250, 5] = np.nan
    rows[:, 6], rows[:, 7] = 1.5 * np.cos(33 * t), 2 * t - 0.3
    return t, rows


@pytest.mark.parametrize("saturation", [None, ([-1.0, -1.0], [1.0, 1.0])])
def test_the_kernels_reduction_gives_the_reducers_numbers_on_the_same_samples(saturation):
    from heli_cli.sim.compiled import reduce_sample

    t, rows = hand_samples()
    limits = () if saturation is None else saturation
    reference = StepReducer(1e-3, *limits)
    for sl in (slice(0, 1), slice(1, 137), slice(137, 138), slice(138, None)):
        reference.add(t[sl], rows[sl])
    ref = reference.result()
    # the kernel's path: numpy for the first samples, the compiled reduction for the rest, numpy for a last one
    # (the state handed over both ways, as simulate_compiled and step_metrics.finish do)
    mixed = StepReducer(1e-3, *limits)
    mixed.add(t[:50], rows[:50])
    running = mixed.running()
    for k in range(50, t.size - 1):
        reduce_sample(running, t[k], rows[k])
    mixed.load(running)
    mixed.add(t[-1:], rows[-1:])
    out = mixed.result()
    for name in STEP_FIELDS:
        np.testing.assert_array_equal(getattr(out, name), getattr(ref, name), err_msg=name)  # the same rounding
    assert out.crossing == ref.crossing and ref.crossing is not None and ref.crossing[1] == "pitch"
    assert np.all(ref.violations >= 1) and np.isnan(ref.max_abs_xi[1])
    assert (ref.saturated_time[0] > 0) == (saturation is not None)
    # from the very first sample on, in the kernel
    fresh = StepReducer(1e-3, *limits)
    running = fresh.running()
    for k in range(t.size):
        reduce_sample(running, t[k], rows[k])
    fresh.load(running)
    for name in STEP_FIELDS:
        np.testing.assert_array_equal(getattr(fresh.result(), name), getattr(ref, name), err_msg=name)


#: Case 2 in a tube around the reference shrinking from 1 to 0.05 rad (tau 0.1 s): it starts inside, leaves the
#: tube and comes back twice on both axes, and leaves, enters and leaves saturation
TUBE = ('case="2"', "envelope=tube", "envelope.final_lower_width=[0.05,0.05]",
        "envelope.final_upper_width=[0.05,0.05]", "envelope.tau=0.1")
RUNS = {
    "case 1 (saturating)": ('case="1"', "sim.T=1"),
    "case 2": ('case="2"', "sim.T=1"),
    "case 3": ('case="3"', "sim.T=1"),
    "barrier crossing": ('case="3"', "disturbance=pulse", "disturbance.amplitude=[400,400]", "disturbance.t_on=0.2",
                         "sim.T=0.497", "sim.log_every=7"),
    "crossings between steps": TUBE + ("sim.T=0.994", "sim.log_every=7"),
}


@pytest.mark.parametrize("name", RUNS)
def test_compiled_step_metrics_are_the_numpy_references_to_1e_12(experiment_for, name):
    e = experiment_for(*RUNS[name])
    a, b = simulate_compiled(e.loop, e.initial_state, e.solver), simulate_rk4(e.loop, e.initial_state, e.solver)
    assert_same_steps(a, b, 1e-12)
    steps = b.info["step_metrics"]
    if name == "barrier crossing":
        assert b.status == "barrier_crossed" and steps.crossing is not None
    if "saturating" in name or name == "crossings between steps":
        assert np.all(steps.saturated_time > 0)
    if name == "crossings between steps":
        assert_crossings_within_steps(steps)


def assert_crossings_within_steps(steps):
    """Both axes left the envelope and came back, and the time outside is not a whole number of steps."""
    assert np.all(steps.violations >= 2)
    whole = steps.time_outside / steps.dt
    assert np.all(np.abs(whole - np.round(whole)) > 1e-3)


def test_a_crossing_that_spans_a_chunk_boundary_is_located_as_in_one_chunk(experiment_for):
    # one step per chunk: every crossing (out of the envelope, back in, into and out of saturation) spans a boundary
    e = experiment_for(*TUBE, "sim.T=1", "sim.log_every=1")
    whole = simulate_compiled(e.loop, e.initial_state, e.solver, chunk_steps=10_000, overlap=False)
    for chunked in (simulate_compiled(e.loop, e.initial_state, e.solver, chunk_steps=1, overlap=False),
                    simulate_compiled(e.loop, e.initial_state, e.solver, chunk_steps=1)):
        assert_same_steps(chunked, whole, 0.0)
    assert_crossings_within_steps(whole.info["step_metrics"])
    assert_same_steps(whole, simulate_rk4(e.loop, e.initial_state, e.solver), 1e-12)
