"""Same config, same numbers: bit-identical reruns and `heli verify`."""

import json
import shutil

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.sim.simulate import simulate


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


def _verify(run_dir):
    return CliRunner().invoke(app, ["verify", str(run_dir)])


def _copy(run_dir, tmp_path, name):
    return shutil.copytree(run_dir, tmp_path / name)


def test_verify_reports_a_missing_time_series_and_an_edited_status(tmp_path, monkeypatch):
    run_dir = _one_run(tmp_path, monkeypatch, "case=1", "sim.T=0.3")
    no_series = _copy(run_dir, tmp_path, "no_series")
    (no_series / "timeseries.parquet").unlink()
    result = _verify(no_series)
    assert result.exit_code == 1 and "missing timeseries.parquet" in result.output, result.output
    edited = _copy(run_dir, tmp_path, "edited")
    record = json.loads((edited / "metrics.json").read_text())
    record["status"], record["message"] = "barrier_crossed", "edited by hand"
    (edited / "metrics.json").write_text(json.dumps(record))
    result = _verify(edited)
    assert result.exit_code == 1
    assert "status: recorded 'barrier_crossed', now 'ok'" in result.output and "message: recorded" in result.output


def test_verify_refuses_a_malformed_metrics_json_in_one_line(tmp_path, monkeypatch):
    run_dir = _one_run(tmp_path, monkeypatch, "case=1", "sim.T=0.05")
    for i, text in enumerate(["", "[1, 2, 3]", "NaN", "{not json", '{"status": 5, "metrics": "x"}']):
        broken = _copy(run_dir, tmp_path, f"broken{i}")
        (broken / "metrics.json").write_text(text)
        result = _verify(broken)
        assert result.exit_code == 2 and "Traceback" not in result.output, text
        assert result.output.strip().count("\n") == 0 and "metrics.json: not a readable run record" in result.output


def test_verify_matches_a_run_made_with_an_interpolation(tmp_path, monkeypatch):
    """The recorded hash is of the resolved, typed config: ${oc.env:...} in an int field is that int."""
    monkeypatch.setenv("HELI_TEST_SEED", "4")
    run_dir = _one_run(tmp_path, monkeypatch, "case=1", "sim.T=0.2", "disturbance=noise",
                       "disturbance.seed=${oc.env:HELI_TEST_SEED}", "metrics.settle_window=${sim.T}")
    assert "${oc.env:HELI_TEST_SEED}" in (run_dir / ".hydra" / "config.yaml").read_text()
    result = _verify(run_dir)
    assert result.exit_code == 0 and "matches" in result.output, result.output
    monkeypatch.setenv("HELI_TEST_SEED", "5")  # now another config: the hash says so
    result = _verify(run_dir)
    assert result.exit_code == 1 and "config hash differs" in result.output
    monkeypatch.delenv("HELI_TEST_SEED")
    result = _verify(run_dir)
    assert result.exit_code == 2 and "disturbance.seed: does not resolve now" in result.output


def test_verify_reruns_a_monte_carlo_study_and_compares_its_tables(tmp_path, monkeypatch):
    run_dir = _one_run(tmp_path, monkeypatch, "case=1", "sim.T=0.1", "mc.n=3", "mc.plant_spread=0.2")
    result = _verify(run_dir)
    assert result.exit_code == 0, result.output
    assert "mc_metrics.parquet" in result.output and "mc_summary.json" in result.output
    tampered = _copy(run_dir, tmp_path, "tampered")
    rows = pd.read_parquet(tampered / "mc_metrics.parquet")
    rows.loc[1, "rmse_z1_2"] *= 1 + 1e-15
    rows.to_parquet(tampered / "mc_metrics.parquet", index=False)
    summary = json.loads((tampered / "mc_summary.json").read_text())
    summary["left_envelope"]["count"] = 1
    (tampered / "mc_summary.json").write_text(json.dumps(summary))
    (tampered / "mc_worst_timeseries.parquet").unlink()
    result = _verify(tampered)
    assert result.exit_code == 1
    for line in ("mc_metrics rmse_z1_2: max |difference|", "mc_summary.left_envelope.count: recorded 1, now 0",
                 "missing mc_worst_timeseries.parquet"):
        assert line in result.output, result.output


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
