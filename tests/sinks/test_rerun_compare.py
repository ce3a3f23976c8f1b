"""A sweep overlays in one comparison recording: each run's series under the same panels."""

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.cli.view import collect_recordings, comparison_for
from test_rerun_sink import read_back, series


def test_three_case_sweep_overlays_in_one_recording(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", "-m", "case=1,2,3", "sim.T=0.3", "output.summary=false"])
    assert result.exit_code == 0, result.output
    (sweep,) = list((tmp_path / "outputs" / "sweeps").glob("*/*"))
    recordings = collect_recordings([sweep])
    assert len(recordings) == 3
    target = comparison_for(recordings, [sweep])
    assert target == sweep / "comparison.rrd"
    assert len(collect_recordings([sweep])) == 3  # the overlay is not counted as a run
    timed, _ = read_back(target)
    for k, rec in enumerate(recordings):
        frame = pd.read_parquet(rec.path.parent / "timeseries.parquet")
        np.testing.assert_array_equal(series(timed, f"/compare/tracking/pitch/run{k}"), frame["x1_1"].to_numpy())
        np.testing.assert_array_equal(series(timed, f"/compare/u/V_y/run{k}"), frame["u_2"].to_numpy())
    # case 3 is unsaturated: its u differs from the saturated cases at the start
    u_first = [series(timed, f"/compare/u/V_p/run{k}")[0] for k in range(3)]
    assert u_first[0] == u_first[1] == -24.0 and u_first[2] < -100


def test_a_single_run_needs_no_comparison(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert CliRunner().invoke(app, ["run", "case=1", "sim.T=0.1", "output.summary=false"]).exit_code == 0
    (run,) = list((tmp_path / "outputs" / "runs").glob("*/*"))
    assert comparison_for(collect_recordings([run]), [run]) is None


def test_damaged_runs_and_an_existing_overlay_are_left_alone(tmp_path, monkeypatch, capsys):
    """A malformed metrics.json costs only the name, a truncated time series only that run's line,
    and a comparison.rrd already in the sweep folder is never replaced (the new one goes elsewhere)."""
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", "-m", "disturbance.scale=0.5,0.75,1", "sim.T=0.1", "output.summary=false", "hydra.sweep.dir=sw"])
    assert result.exit_code == 0, result.output
    sweep = tmp_path / "sw"
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir() and p.name[0].isdigit())
    names = [r.name for r in collect_recordings([sweep])]
    (jobs[0] / "metrics.json").write_text("[1, 2, 3]")
    (jobs[2] / "timeseries.parquet").write_bytes((jobs[2] / "timeseries.parquet").read_bytes()[:100])
    (sweep / "comparison.rrd").write_bytes(b"an overlay from before")
    recordings = collect_recordings([sweep])
    assert [r.name for r in recordings] == names  # job 0 is named from its .hydra snapshot instead
    target = comparison_for(recordings, [sweep])
    assert target is not None and target.parent != sweep and target.stat().st_size > 0
    assert (sweep / "comparison.rrd").read_bytes() == b"an overlay from before"
    assert "left out of the comparison" in capsys.readouterr().err
