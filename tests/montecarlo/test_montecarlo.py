"""Monte Carlo: sampling, Clopper-Pearson interval, reproducibility, the run folder."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.metrics.core import compute_metrics
from heli_cli.model.plant import PlantParams
from heli_cli.montecarlo import runner, sampling, stats
from heli_cli.sim.compiled import simulate_compiled


def test_clopper_pearson_hand_checked_values():
    lo, hi = stats.clopper_pearson(0, 20)
    assert lo == 0.0
    assert hi == pytest.approx(1 - 0.025 ** (1 / 20), rel=1e-9)  # P(X = 0) = (1 - p)^20 = 0.025
    lo, hi = stats.clopper_pearson(20, 20)
    assert (lo, hi) == (pytest.approx(0.025 ** (1 / 20), rel=1e-9), 1.0)
    # 1 of 10: the upper bound p solves P(X <= 1) = (1-p)^10 + 10 p (1-p)^9 = 0.025
    lo, hi = stats.clopper_pearson(1, 10)
    assert (1 - hi) ** 10 + 10 * hi * (1 - hi) ** 9 == pytest.approx(0.025, abs=1e-9)
    assert 1 - (1 - lo) ** 10 == pytest.approx(0.025, abs=1e-9)  # P(X >= 1) at the lower bound
    with pytest.raises(ValueError):
        stats.clopper_pearson(3, 2)


def test_sampled_parameters_stay_within_the_spread_and_keep_signs():
    nominal = PlantParams()
    d = sampling.draw_rows(2000, 5, 0, 2000, plant_spread=0.2)
    assert d.plant_factors.min() >= 0.8 and d.plant_factors.max() <= 1.2
    assert d.plant_factors.min() < 0.81 and d.plant_factors.max() > 1.19  # the whole range is used
    for factors in d.plant_factors[:50]:
        plant = sampling.perturbed_plant(nominal, d.parameters, factors)
        for name in PlantParams.names():
            v, v0 = getattr(plant, name), getattr(nominal, name)
            assert abs(v - v0) <= 0.2 * abs(v0) + 1e-15 and np.sign(v) == np.sign(v0)
        assert plant.g_o == nominal.g_o  # gravity is not perturbed by default


def test_disturbance_draws_do_not_change_the_plant_draws():
    a = sampling.draw_rows(10, 1, 0, 10, plant_spread=0.2)
    b = sampling.draw_rows(10, 1, 0, 10, plant_spread=0.2, amplitude_spread=0.3, random_phase=True)
    np.testing.assert_array_equal(a.plant_factors, b.plant_factors)
    assert b.phases.shape == (10, 2) and np.all((0 <= b.phases) & (b.phases < 2 * np.pi))
    assert np.all(np.abs(b.amplitude_factors - 1) <= 0.3)


def test_same_seed_same_rows_other_seed_other_rows(experiment_for):
    e = experiment_for('case="1"', "sim.T=0.3")
    settings = runner.StudySettings(n=4, seed=11, plant_spread=0.2, disturbance_amplitude_spread=0.2,
                                    disturbance_phase=True, threads=2)
    a = runner.run(e, settings).rows
    b = runner.run(e, settings).rows
    pd.testing.assert_frame_equal(a, b)
    c = runner.run(e, runner.StudySettings(n=4, seed=12, plant_spread=0.2, threads=2)).rows
    assert not np.allclose(a["rmse_z1_1"], c["rmse_z1_1"])
    assert len(a) == 4 and a["scenario"].tolist() == [0, 1, 2, 3]


def test_zero_spread_rows_equal_the_nominal_run(experiment_for):
    e = experiment_for('case="1"', "sim.T=0.3")
    result = runner.run(e, runner.StudySettings(n=3, seed=0, plant_spread=0.0))
    nominal = compute_metrics(simulate_compiled(e.loop, e.initial_state, e.solver), e.settle_window, e.settle_tol)
    for _, row in result.rows.iterrows():
        for key, value in nominal.items():
            if isinstance(value, float) and math.isnan(value):
                assert math.isnan(row[key])
            else:
                assert row[key] == value, key
    assert result.summary["left_envelope"]["count"] == 0
    worst, bands = runner.views(result)
    assert worst.t.size == 31
    np.testing.assert_array_equal(bands["z1"]["p50"], bands["z1"]["p95"].astype(np.float32))


def test_leaving_the_envelope_is_counted(experiment_for):
    e = experiment_for('case="3"', "disturbance=pulse", "disturbance.amplitude=[400,400]",
                       "disturbance.t_on=0.2", "sim.T=0.4")
    result = runner.run(e, runner.StudySettings(n=3, seed=0, plant_spread=0.05))
    le = result.summary["left_envelope"]
    assert le["count"] == 3 and le["probability"] == 1.0
    assert le["ci95_high"] == 1.0 and le["ci95_low"] == pytest.approx(0.025 ** (1 / 3))
    assert set(result.rows["status"]) == {"barrier_crossed"}


def test_heli_run_mc_writes_rows_and_summary(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["run", "case=1", "mc.n=5", "mc.plant_spread=0.2", "sim.T=0.3"])
    assert res.exit_code == 0, res.output
    (run_dir,) = list((tmp_path / "outputs" / "runs").glob("*/*"))
    rows = pd.read_parquet(run_dir / "mc_metrics.parquet")
    assert len(rows) == 5 and {"plant.M_o", "rmse_z1_1", "left_envelope", "status"} <= set(rows.columns)
    summary = json.loads((run_dir / "mc_summary.json").read_text())
    assert summary["n"] == 5 and set(summary["rmse_z1_1"]) == {"median", "p95", "worst"}
    assert summary["rmse_z1_1"]["worst"] == pytest.approx(rows["rmse_z1_1"].max())
    payload = json.loads((run_dir / "metrics.json").read_text())
    assert payload["status"] == "ok" and payload["metrics"]["left_envelope_count"] == 0


@pytest.mark.parametrize("arg, key", [("mc.n=-1", "mc.n"), ("mc.plant_spread=1.0", "mc.plant_spread"),
                                      ("mc.parameters=[J_opp,bogus]", "mc.parameters"),
                                      ("mc.worst_by=speed", "mc.worst_by")])
def test_bad_mc_values_exit_2_with_one_line(tmp_path, monkeypatch, arg, key):
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(app, ["run", "case=1", "mc.n=2", arg])
    assert res.exit_code == 2
    assert key in res.output and "Traceback" not in res.output
    assert not (tmp_path / "outputs").exists()
