"""Monte Carlo studies stream in chunks: memory flat in mc.n, results equal to one chunk bit for bit (defect 14)."""

import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.montecarlo import runner, sampling, settings as mc_settings
from tests.montecarlo.draws import draw


def test_drawing_rows_in_chunks_gives_the_bits_of_one_draw():
    for n, size, phase in ((10, 3, True), (7, 7, False), (1000, 333, True)):
        whole = draw(n, 5, plant_spread=0.2, amplitude_spread=0.3, random_phase=phase)
        parts = [sampling.draw_rows(n, 5, i, min(n, i + size), plant_spread=0.2, amplitude_spread=0.3, random_phase=phase)
                 for i in range(0, n, size)]
        for field in ("plant_factors", "amplitude_factors", "phases"):
            if getattr(whole, field) is None:
                continue
            joined = np.concatenate([getattr(p, field) for p in parts])
            assert np.array_equal(getattr(whole, field).view(np.uint64), joined.view(np.uint64)), (n, field)


def test_three_chunks_streamed_to_parquet_equal_one_chunk_in_memory(experiment_for, tmp_path, monkeypatch):
    from heli_cli.sim import batch

    e = experiment_for('case="1"', "sim.T=0.2")
    settings = runner.StudySettings(n=5, seed=2, plant_spread=0.2, disturbance_amplitude_spread=0.2,
                                    disturbance_phase=True, threads=2)
    one = runner.run(e, settings, chunk_size=5)
    sizes, real = [], batch.iter_batch

    def counting(members, *args, **kwargs):
        sizes.append(len(members))
        return real(members, *args, **kwargs)

    monkeypatch.setattr(batch, "iter_batch", counting)
    path = tmp_path / "mc_metrics.parquet"
    three = runner.run_to_file(e, settings, path, chunk_size=2)
    assert sizes == [2, 2, 1]  # never more scenarios in flight than a chunk
    assert [pq.ParquetFile(path).metadata.row_group(i).num_rows for i in range(3)] == [2, 2, 1]
    assert three.rows is None and list(tmp_path.iterdir()) == [path]  # no temporary file left
    pd.testing.assert_frame_equal(pd.read_parquet(path), one.rows, check_exact=True)
    assert json.dumps(three.summary) == json.dumps(one.summary)  # the worst scenario's index too
    for name in one.worst_trajectory.signals:
        assert np.array_equal(three.worst_trajectory[name], one.worst_trajectory[name], equal_nan=True)
    for name in runner.BAND_SIGNALS:
        for q, band in one.bands[name].items():
            assert np.array_equal(three.bands[name][q], band, equal_nan=True)


def test_status_counts_order_as_pandas_value_counts():
    status = ["ok", "diverged", "diverged", "ok", "barrier_crossed", "ok"]
    rows = pd.DataFrame({"status": status, "left_envelope": [False] * 6})
    expected = rows["status"].value_counts()
    names = list(dict.fromkeys(status))  # as the study codes them: in order of first appearance
    outcomes = runner._Outcomes(np.array([names.index(s) for s in status], np.int8), names, np.zeros(6, bool))
    counts = runner._summary(lambda c: np.zeros(6), 6, outcomes)["status_counts"]
    assert list(counts.items()) == list(zip(expected.index, expected.tolist()))


def test_a_study_that_cannot_fit_in_memory_is_refused_in_one_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(mc_settings, "available_memory", lambda: 2 * 2**30)
    n = 100_000_000  # 100 M x 32 B = 3 GiB of summary columns
    assert mc_settings.memory_estimate(n) > 2 * 2**30 > mc_settings.memory_estimate(1_000_000)
    res = CliRunner().invoke(app, ["run", "case=1", f"mc.n={n}", "sim.T=0.1"])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert "mc.n" in res.output and "GiB" in res.output and res.output.strip().count("\n") == 0, res.output
    assert not (tmp_path / "outputs").exists()


def test_describe_in_place_gives_numpy_s_order_statistics_and_leaves_the_column_alone():
    from heli_cli.montecarlo import stats

    rng = np.random.default_rng(1)
    for n in (1, 2, 4, 101, 12345):
        values = rng.standard_normal(n)
        values[3::7] = np.nan
        kept = values.copy()
        finite = values[np.isfinite(values)]
        assert stats.describe(values) == {"median": float(np.median(finite)), "p95": float(np.percentile(finite, 95)),
                                          "worst": float(np.max(finite))}
        assert np.array_equal(values, kept, equal_nan=True)
