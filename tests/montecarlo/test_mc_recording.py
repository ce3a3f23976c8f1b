"""A Monte Carlo run's recording: the worst scenario and percentile bands, not one line per scenario."""

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from heli_cli.cli.app import app
from tests.sinks.test_rerun_sink import read_back, series


def test_mc_recording_holds_worst_case_and_bands(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", "case=1", "mc.n=6", "mc.plant_spread=0.2", "sim.T=1", "output.summary=false"])
    assert result.exit_code == 0, result.output
    (run,) = list((tmp_path / "outputs" / "runs").glob("*/*"))
    timed, _ = read_back(run / "recording.rrd")
    worst = pd.read_parquet(run / "mc_worst_timeseries.parquet")
    np.testing.assert_array_equal(series(timed, "/tracking/pitch/output"), worst["x1_1"].to_numpy())
    p5, p50, p95 = (series(timed, f"/mc_bands/x1/pitch/{q}") for q in ("p5", "p50", "p95"))
    assert p5.size == p50.size == p95.size > 10
    assert np.all(p5 <= p50 + 1e-12) and np.all(p50 <= p95 + 1e-12) and np.any(p95 - p5 > 0)
    entities = {c.split(":")[0] for c in timed.column_names if ":" in c}
    assert not any("scenario" in e for e in entities) and sum(e.startswith("/mc_bands/") for e in entities) == 18
