"""The terminal summary of a run: per-axis values in their axis' column, one-value rows once, units,
wall time, the next commands (paste-able, and they work); progress while the kernel compiles; k/N per sweep job."""

import io
import json
import math
import os
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rich.console import Console
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.environment import JOBS_ENV
from heli_cli.metrics.labels import LABELS, RUN_LABELS, SUMMARY, SUMMARY_RUN
from heli_cli.sinks import terminal

UNIT = re.compile(r" \[[^\]]+\]$")


def table_rows(text: str) -> list[list[str]]:
    """The body rows of every rich table in ``text``: the cells between the box characters."""
    return [[c.strip() for c in line.strip().strip("│").split("│")] for line in text.splitlines()
            if line.strip().startswith("│")]


def number(cell: str):
    return None if cell == "-" else float(cell)


def check_value(cell: str, expected) -> None:
    """A printed cell against the value in metrics.json (printed with 4 significant digits)."""
    if expected is None or (isinstance(expected, float) and math.isnan(expected)):
        assert cell == "-"
    else:
        assert number(cell) == pytest.approx(expected, rel=1e-3, abs=1e-12)


def test_each_axis_value_sits_in_its_axis_column_and_shared_values_once():
    # pitch and yaw values that cannot be confused, and one-value metrics unlike both
    metrics = {"status": "ok", "t_end": 1.5}
    for i, name in enumerate(SUMMARY):
        metrics[f"{name}_1"], metrics[f"{name}_2"] = 1.0 + i, 100.0 + i
    metrics.update(W_norm_peak=7.25, W_norm_final=3.5, Dhat_peak=0.75, Dhat_final=-0.5, max_abs_z1_late_2=None)
    console = Console(record=True, width=200)
    for table in terminal.summary_tables(metrics, "heli run case=1", wall_time_s=12.345):
        console.print(table)
    rows = table_rows(console.export_text())
    axis_rows = {r[0]: r[1:] for r in rows if len(r) == 3}
    one_rows = [r for r in rows if len(r) == 2]
    assert list(axis_rows) == [LABELS[n].header for n in SUMMARY]
    for name in SUMMARY:
        pitch, yaw = axis_rows[LABELS[name].header]
        check_value(pitch, metrics[f"{name}_1"])
        check_value(yaw, metrics[f"{name}_2"])
    assert [r[0] for r in one_rows] == ["status", *(RUN_LABELS[n].header for n in SUMMARY_RUN)]
    values = dict(one_rows)
    assert values["status"] == "ok"
    for name in ("W_norm_peak", "W_norm_final", "Dhat_peak", "Dhat_final", "t_end"):
        check_value(values[RUN_LABELS[name].header], metrics[name])
    assert values["wall time [s]"] == "12.35"


def test_every_label_has_a_unit():
    for label in (*LABELS.values(), *RUN_LABELS.values()):
        assert label.unit and UNIT.search(label.header), label


def run_and_read(tmp_path, monkeypatch, *args):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("COLUMNS", "200")
    result = CliRunner().invoke(app, ["run", "case=1", "sim.T=0.3", *args])
    assert result.exit_code == 0, result.output
    (run_dir,) = [p.parent for p in tmp_path.glob("outputs/runs/*/*/metrics.json")]
    return result.stdout, run_dir, json.loads((run_dir / "metrics.json").read_text())


def next_lines(out: str) -> list[str]:
    lines = out.splitlines()
    return [line.strip() for line in lines[lines.index("next:") + 1:] if line.startswith("  heli ")]


def test_heli_run_summary_matches_metrics_json_and_its_next_commands_work(tmp_path, monkeypatch):
    out, run_dir, payload = run_and_read(tmp_path, monkeypatch)
    metrics = payload["metrics"]
    rows = table_rows(out)
    axis_rows = [r for r in rows if len(r) == 3]
    assert len(axis_rows) == len(SUMMARY)
    for (label, pitch, yaw), name in zip(axis_rows, SUMMARY):
        assert label == LABELS[name].header
        check_value(pitch, metrics[f"{name}_1"])
        check_value(yaw, metrics[f"{name}_2"])
    one = [r for r in rows if len(r) == 2]
    labels = [r[0] for r in rows]
    for name in SUMMARY_RUN:  # once, in a row of its own
        assert labels.count(RUN_LABELS[name].header) == 1
    values = dict(one)
    assert values["status"] == payload["status"] == "ok"
    for name in ("W_norm_peak", "W_norm_final", "Dhat_peak", "Dhat_final", "t_end"):
        check_value(values[RUN_LABELS[name].header], metrics[name])
    assert float(values["wall time [s]"]) == pytest.approx(payload["wall_time_s"], abs=0.006)
    assert all(UNIT.search(label) for label in labels if label != "status")
    # the folder and the commands, relative to the working directory, as one would paste them
    assert f"run folder: {run_dir.relative_to(tmp_path)}" in out.splitlines()
    commands = next_lines(out)
    assert [shlex.split(c)[:2] for c in commands] == [["heli", "view"], ["heli", "plot"], ["heli", "table"]]
    assert all(tmp_path / shlex.split(c)[2] == run_dir for c in commands)
    # pasted into a shell (heli on PATH, as after installing)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}", "MPLBACKEND": "Agg"}
    for command in commands[1:]:  # heli view would open a viewer
        done = subprocess.run(command, shell=True, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, (command, done.stderr)
    assert (run_dir / "figure2.png").stat().st_size > 10_000
    assert "ok" in done.stdout and "rmse_z1_1" in done.stdout  # heli table: the run's row


def test_no_view_command_without_a_recording(tmp_path, monkeypatch):
    out, run_dir, _ = run_and_read(tmp_path, monkeypatch, "rerun.enabled=false")
    assert not (run_dir / "recording.rrd").exists()
    assert [shlex.split(c)[1] for c in next_lines(out)] == ["plot", "table"]


def test_monte_carlo_report_has_wall_time_and_next_commands(tmp_path, monkeypatch):
    out, run_dir, payload = run_and_read(tmp_path, monkeypatch, "mc.n=3", "mc.plant_spread=0.1", "rerun.enabled=false")
    wall = [line for line in out.splitlines() if line.startswith("wall time [s]: ")]
    assert len(wall) == 1 and float(wall[0].split(": ")[1]) == pytest.approx(payload["wall_time_s"], abs=0.006)
    commands = next_lines(out)  # no timeseries.parquet in a study: heli plot does not apply
    assert commands == [f"heli table {run_dir.relative_to(tmp_path)}"]
    result = CliRunner().invoke(app, shlex.split(commands[0])[1:])
    assert result.exit_code == 0, result.output


def test_sweep_job_lines_count_k_of_n_and_resume_keeps_the_count(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", "-m", "disturbance.scale=0.5,0.75,1", "sim.T=0.05", "rerun.enabled=false", "hydra.sweep.dir=sw"])
    assert result.exit_code == 0, result.output
    assert JOBS_ENV not in os.environ  # Hydra set it around each job only
    jobs = sorted(p.name for p in (tmp_path / "sw").iterdir() if p.is_dir())
    lines = [line for line in result.stdout.splitlines() if re.match(r"\d+/\d+ ", line)]
    assert [line.split(":")[0] for line in lines] == [f"{k}/3 {name}" for k, name in enumerate(jobs, 1)]
    assert all(": ok, " in line and line.endswith(" s") for line in lines)
    assert "  heli table sw" in result.stdout.splitlines() and "  heli plot sw" in result.stdout.splitlines()
    again = CliRunner().invoke(app, ["run", "--resume", "sw"])
    assert again.exit_code == 0, again.output
    skipped = [line for line in again.stdout.splitlines() if line.endswith("skipped (done)")]
    assert [line.split(":")[0] for line in skipped] == [f"{k}/3 {name}" for k, name in enumerate(jobs, 1)]


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def wait_for(stream: io.StringIO, needle: str, deadline_s: float = 10.0) -> None:
    end = time.monotonic() + deadline_s
    while needle not in stream.getvalue():
        assert time.monotonic() < end, f"{needle!r} never shown: {stream.getvalue()[-300:]!r}"
        time.sleep(0.02)


def test_progress_says_compiling_until_the_first_update(monkeypatch):
    from heli_cli.sinks.mc_report import study_progress

    for bar, first in ((lambda: terminal.progress_bar(2.0, "simulating", compiling=True), 0.5),
                       (lambda: study_progress(4, compiling=True), 1)):
        screen = FakeTerminal()
        monkeypatch.setattr(sys, "stderr", screen)
        with bar() as update:
            wait_for(screen, terminal.COMPILING)
            update(first)
            mark = len(screen.getvalue())
            wait_for(screen, "simulating" if first == 0.5 else "Monte Carlo")
            assert terminal.COMPILING not in screen.getvalue()[mark:]


def test_progress_is_silent_off_a_terminal(monkeypatch, capsys):
    from heli_cli.sinks.mc_report import study_progress

    with terminal.progress_bar(2.0, "simulating", compiling=True) as update, study_progress(3, compiling=True) as done:
        assert update is None and done is None
    assert capsys.readouterr() == ("", "")
