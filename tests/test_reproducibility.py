"""Same config, same numbers: bit-identical reruns and `heli verify`."""

import json

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.sim.integrate import simulate


def test_two_simulations_are_bit_identical(experiment_for):
    a = experiment_for('case="1"', "sim.T=0.5", "disturbance=noise")
    b = experiment_for('case="1"', "sim.T=0.5", "disturbance=noise")
    ta, tb = simulate(a.loop, a.initial_state, a.solver), simulate(b.loop, b.initial_state, b.solver)
    for name in ta.signals:
        assert np.array_equal(ta[name], tb[name], equal_nan=True), name


def test_noise_seed_changes_the_run(experiment_for):
    a = experiment_for('case="1"', "sim.T=0.3", "disturbance=noise")
    b = experiment_for('case="1"', "sim.T=0.3", "disturbance=noise", "disturbance.seed=1")
    assert not np.array_equal(simulate(a.loop, a.initial_state, a.solver)["d"], simulate(b.loop, b.initial_state, b.solver)["d"])


def _one_run(tmp_path, monkeypatch, *args):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", *args, "output.summary=false", "rerun.enabled=false"])
    assert result.exit_code == 0, result.output
    (run_dir,) = [p.parent for p in tmp_path.glob("outputs/runs/*/*/.hydra")]
    return run_dir


def test_verify_matches_an_untouched_run(tmp_path, monkeypatch):
    run_dir = _one_run(tmp_path, monkeypatch, "case=2", "sim.T=0.4", "disturbance=noise")
    result = CliRunner().invoke(app, ["verify", str(run_dir)])
    assert result.exit_code == 0 and "matches" in result.output


def test_verify_reports_a_tampered_time_series(tmp_path, monkeypatch):
    run_dir = _one_run(tmp_path, monkeypatch, "case=1", "sim.T=0.4")
    frame = pd.read_parquet(run_dir / "timeseries.parquet")
    frame.loc[10, "u_1"] += 1e-12
    frame.to_parquet(run_dir / "timeseries.parquet", index=False)
    result = CliRunner().invoke(app, ["verify", str(run_dir)])
    assert result.exit_code == 1 and "timeseries u_1" in result.output


def test_verify_reports_a_changed_config(tmp_path, monkeypatch):
    run_dir = _one_run(tmp_path, monkeypatch, "case=1", "sim.T=0.4")
    snapshot = run_dir / ".hydra" / "config.yaml"
    snapshot.write_text(snapshot.read_text().replace("c2:\n  - 15.0", "c2:\n  - 16.0"))
    result = CliRunner().invoke(app, ["verify", str(run_dir)])
    assert result.exit_code == 1 and "config hash differs" in result.output


def test_verify_refuses_a_folder_that_is_not_a_run(tmp_path):
    result = CliRunner().invoke(app, ["verify", str(tmp_path)])
    assert result.exit_code == 2 and "not a finished run folder" in result.output


def test_metrics_json_is_strict_json(tmp_path, monkeypatch):
    run_dir = _one_run(tmp_path, monkeypatch, "case=1", "sim.T=0.4")
    text = (run_dir / "metrics.json").read_text()
    assert "NaN" not in text and json.loads(text)["metrics"]["max_abs_z1_late_1"] is None


def test_joblib_worker_and_in_process_runs_are_bit_identical(tmp_path, monkeypatch):
    """The same config gives the same bits in a joblib worker process as in this one (compiled path)."""
    single = _one_run(tmp_path, monkeypatch, "case=1", "sim.T=0.5", "disturbance=noise")
    sweep = tmp_path / "sweep"
    result = CliRunner().invoke(app, ["run", "-m", "case=1,2", "sim.T=0.5", "disturbance=noise", "output.summary=false",
                                      "rerun.enabled=false", "hydra/launcher=local_parallel", f"hydra.sweep.dir={sweep}"])
    assert result.exit_code == 0, result.output
    (job,) = [p for p in sweep.iterdir() if p.name.startswith("0_")]
    a, b = pd.read_parquet(single / "timeseries.parquet"), pd.read_parquet(job / "timeseries.parquet")
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    ma, mb = (json.loads((p / "metrics.json").read_text())["metrics"] for p in (single, job))
    assert ma == mb
