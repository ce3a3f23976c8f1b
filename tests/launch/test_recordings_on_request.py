"""A sweep longer than ``SWEEP_RECORDINGS_MAX`` jobs leaves its jobs' recordings to ``heli view``, which makes
each from the job's folder: the same series, metadata and limits as the recording the run writes itself."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.sinks.run_folder import RECORDING, TIMESERIES

SWEEP = ["-m", "controller.rbf.seed=0,1", "sim.T=0.2", "output.summary=false"]


def _jobs(sweep: Path) -> list[Path]:
    return sorted((p for p in sweep.iterdir() if p.is_dir() and p.name[0].isdigit()), key=lambda p: int(p.name.split("_")[0]))


def test_a_long_sweep_leaves_recordings_to_heli_view_which_makes_the_runs_own(in_tmp, monkeypatch):
    from tests.sinks.test_rerun_sink import assert_same_recording

    import heli_cli.launch.recordings as recordings
    from heli_cli.cli.view import make_recordings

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
        assert_same_recording(a / RECORDING, b / RECORDING)


@pytest.mark.parametrize("overrides, listed", [([], True), (["rerun.enabled=false"], False),
                                               (["output.timeseries=false"], False)])
def test_only_a_run_that_would_have_recorded_gets_a_recording_on_request(in_tmp, overrides, listed):
    from heli_cli.launch.recordings import missing_recordings

    assert CliRunner().invoke(app, ["run", "sim.T=0.1", "output.summary=false", *overrides, "hydra.run.dir=run"]).exit_code == 0
    (in_tmp / "run" / RECORDING).unlink(missing_ok=True)
    assert missing_recordings(in_tmp / "run") == ([in_tmp / "run"] if listed else [])
