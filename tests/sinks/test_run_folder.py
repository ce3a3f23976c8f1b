"""The run-folder format has one home: what a run writes is what heli_cli.sinks.run_folder names and reads back."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.sinks import run_folder as rf


def test_a_run_writes_only_the_files_the_format_names_and_they_read_back(in_tmp):
    result = CliRunner().invoke(app, ["run", "sim.T=0.05", "output.summary=false", "saturation.high=[20,21]"])
    assert result.exit_code == 0, result.output
    (run_dir,) = [p.parent for p in in_tmp.glob(f"outputs/runs/*/*/{rf.METRICS}")]
    known = {rf.METRICS, rf.TIMESERIES, rf.RECORDING, rf.SNAPSHOT}
    assert {p.name for p in run_dir.iterdir()} == known
    assert {p.name for p in (run_dir / rf.SNAPSHOT).iterdir()} >= {
        name.split("/", 1)[1] for name in (rf.CONFIG_SNAPSHOT, rf.OVERRIDES_SNAPSHOT, rf.HYDRA_SNAPSHOT)}
    assert rf.is_job(run_dir) and not rf.is_sweep(run_dir)
    payload = rf.read_metrics(run_dir)
    assert rf.usable(payload) and payload["status"] == "ok"
    assert rf.read_overrides(run_dir, None) == ["sim.T=0.05", "output.summary=false", "saturation.high=[20,21]"]
    series = rf.read_timeseries(run_dir)
    assert series["t"].iloc[-1] == pytest.approx(0.05)
    assert rf.saturation_limits(run_dir) == ([-24.0, -24.0], [20.0, 21.0])  # the override, read from the snapshot
    assert rf.snapshot_choices(run_dir)["case"] == "1"
    assert rf.snapshot_config(run_dir)["sim"]["T"] == 0.05


def test_a_sweep_folder_and_its_job_numbers(in_tmp):
    sweep = in_tmp / "sw"
    result = CliRunner().invoke(app, ["run", "-m", "sim.T=0.05,0.06", "output.summary=false", "rerun.enabled=false",
                                      f"hydra.sweep.dir={sweep}"])
    assert result.exit_code == 0, result.output
    assert rf.is_sweep(sweep) and not rf.is_job(sweep)
    jobs = sorted((p for p in sweep.iterdir() if rf.is_job(p)), key=rf.job_number)
    assert [rf.job_number(p) for p in jobs] == [0, 1]
    assert rf.sweep_task_overrides(sweep) == ["sim.T=0.05,0.06", "output.summary=false", "rerun.enabled=false"]
    assert {p.name for p in sweep.iterdir() if p.is_file()} >= {rf.SWEEP_MARKER, *rf.TABLE_NAMES}


def test_damaged_snapshots_read_as_nothing_not_an_exception(tmp_path):
    (tmp_path / rf.SNAPSHOT).mkdir()
    for name in (rf.CONFIG_SNAPSHOT, rf.HYDRA_SNAPSHOT, rf.OVERRIDES_SNAPSHOT):
        (tmp_path / name).write_text("{unclosed: [")
    (tmp_path / rf.SWEEP_MARKER).write_text(": : :")
    assert rf.snapshot_config(tmp_path) == {} and rf.snapshot_choices(tmp_path) == {}
    assert rf.read_overrides(tmp_path, None, expected=("a=1",)) == ["a=1"]
    assert rf.saturation_limits(tmp_path) is None
    assert rf.read_sweep_record(tmp_path) == {} and rf.sweep_task_overrides(tmp_path) == []
    assert rf.read_metrics(tmp_path)["status"] == rf.MISSING
