"""A sweep longer than ``SWEEP_RECORDINGS_MAX`` jobs leaves its jobs' recordings to ``heli view``, which makes
each from the job's folder: the same series, metadata and limits as the recording the run writes itself."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.sinks.run_folder import RECORDING, TIMESERIES

SWEEP = ["-m", "controller.rbf.seed=0,1", "sim.T=0.2", "output.summary=false"]


def _jobs(sweep: Path) -> list[Path]:
    return sorted((p for p in sweep.iterdir() if p.is_dir() and p.name[0].isdigit()), key=lambda p: int(p.name.split("_")[0]))


def test_a_long_sweep_leaves_recordings_to_heli_view_which_makes_the_runs_own(in_tmp, monkeypatch):
    from test_rerun_sink import read_back

    import heli_cli.launch.recordings as recordings
    from heli_cli.cli.view import make_recordings
    from heli_cli.sinks import rerun_layout as layout

    assert CliRunner().invoke(app, ["run", *SWEEP, "hydra.sweep.dir=written"]).exit_code == 0
    monkeypatch.setattr(recordings, "SWEEP_RECORDINGS_MAX", 1)  # these 2 jobs are then a long sweep
    result = CliRunner().invoke(app, ["run", *SWEEP, "hydra.sweep.dir=left"])
    assert result.exit_code == 0 and "recordings: made on request" in result.output
    written, left = _jobs(in_tmp / "written"), _jobs(in_tmp / "left")
    assert all((j / RECORDING).is_file() for j in written)
    assert not any((j / RECORDING).exists() for j in left) and all((j / TIMESERIES).is_file() for j in left)

    assert make_recordings(recordings.missing_recordings(in_tmp / "left")) == 2
    assert make_recordings(recordings.missing_recordings(in_tmp / "left")) == 0  # made once; an existing file is never replaced
    for a, b in zip(written, left):
        (timed_a, static_a), (timed_b, static_b) = read_back(a / RECORDING), read_back(b / RECORDING)
        columns = sorted(c for c in timed_a.column_names if c.endswith(":Scalars:scalars"))
        assert columns == sorted(c for c in timed_b.column_names if c.endswith(":Scalars:scalars")) and len(columns) > 10
        for column in columns:
            order_a, order_b = (np.argsort(t.column(layout.TIMELINE).to_numpy()) for t in (timed_a, timed_b))
            cells_a = [timed_a.column(column).to_pylist()[i] for i in order_a]
            cells_b = [timed_b.column(column).to_pylist()[i] for i in order_b]
            assert cells_a == cells_b, column
        for path in (layout.META_OVERRIDES, layout.META_METRICS, layout.META_CONFIG):
            text_a, text_b = ([c for c in s.column(f"{path}:TextDocument:text").to_pylist() if c] for s in (static_a, static_b))
            assert text_a == text_b, path


@pytest.mark.parametrize("overrides, listed", [([], True), (["rerun.enabled=false"], False),
                                               (["output.timeseries=false"], False)])
def test_only_a_run_that_would_have_recorded_gets_a_recording_on_request(in_tmp, overrides, listed):
    from heli_cli.launch.recordings import missing_recordings

    assert CliRunner().invoke(app, ["run", "sim.T=0.1", "output.summary=false", *overrides, "hydra.run.dir=run"]).exit_code == 0
    (in_tmp / "run" / RECORDING).unlink(missing_ok=True)
    assert missing_recordings(in_tmp / "run") == ([in_tmp / "run"] if listed else [])
