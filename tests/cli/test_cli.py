"""`heli run` end to end: the run folder, errors as one line with exit 2, nothing half-written."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app


def run_folders(root: Path):
    return sorted(p.parent for p in root.glob("outputs/**/.hydra"))


def test_heli_run_writes_the_run_folder(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "heli_cli", "run", "case=1", "sim.T=2"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    (run_dir,) = run_folders(tmp_path)
    assert run_dir.parent.parent.name == "runs"
    for name in ("config.yaml", "overrides.yaml", "hydra.yaml"):
        assert (run_dir / ".hydra" / name).is_file()
    frame = pd.read_parquet(run_dir / "timeseries.parquet")
    assert frame["t"].iloc[-1] == pytest.approx(2.0) and len(frame) == 201
    payload = json.loads((run_dir / "metrics.json").read_text())
    assert payload["status"] == "ok" and payload["metrics"]["t_end"] == 2.0
    assert payload["overrides"] == ['case="1"', "sim.T=2"]
    assert payload["provenance"]["config_hash"] and payload["provenance"]["seeds"] == {"rbf": 0}
    assert "RMSE z1 [rad]" in proc.stdout and str(run_dir.name) in proc.stdout.replace("\n", "")
    assert not list(run_dir.glob(".*.tmp"))


@pytest.mark.parametrize("args,needle", [
    (["case=7"], "case=7: unknown option; allowed: 1, 2, 3"),
    (["sim.dt=-1"], "sim.dt: must be > 0"),
    (["controller.c3=1"], "controller.c3"),
    (["initial.x1=[5,0]"], "initial.x1"),
    (["controller.sample_time=0.001", "sensors=encoder", "sensors.counts=[0,8192]"], "sensors.counts: must be whole numbers >= 1"),
    (["sensors=encoder"], "sensors: needs a digital controller"),
])
def test_bad_input_exit_code_two_one_line_no_folder(tmp_path, args, needle):
    """The first as the shell runs it; the others through the same ``main`` in this process (tests/in_process.py:
    an exception there fails the test as a traceback would)."""
    if args == ["case=7"]:
        proc = subprocess.run([sys.executable, "-m", "heli_cli", "run", *args], cwd=tmp_path,
                              capture_output=True, text=True, timeout=120)
    else:
        from in_process import heli_main

        proc = heli_main("run", *args, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr
    assert not (tmp_path / "outputs").exists()


def test_multirun_of_the_three_cases_in_process(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", "-m", "case=1,2,3", "sim.T=0.3"])
    assert result.exit_code == 0, result.output
    jobs = sorted(p for p in (tmp_path / "outputs" / "sweeps").glob("*/*/*") if p.is_dir())
    assert [p.name for p in jobs] == ["0_case=1,sim.T=0.3", "1_case=2,sim.T=0.3", "2_case=3,sim.T=0.3"]
    statuses = [json.loads((p / "metrics.json").read_text())["status"] for p in jobs]
    assert statuses == ["ok", "ok", "ok"]


def test_runs_twice_in_one_process(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for _ in range(2):
        assert CliRunner().invoke(app, ["run", "case=2", "sim.T=0.1", "output.summary=false"]).exit_code == 0
    assert len(run_folders(tmp_path)) == 2


def test_user_config_dir_adds_options(tmp_path, monkeypatch):
    own = tmp_path / "myconf" / "disturbance"
    own.mkdir(parents=True)
    (own / "gust.yaml").write_text("defaults:\n  - base_pulse\n  - _self_\namplitude: [3.0, 0.0]\nt_on: 0.1\nt_off: 0.2\n")
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["run", "--config-dir", str(tmp_path / "myconf"), "disturbance=gust", "sim.T=0.3"])
    assert result.exit_code == 0, result.output
    (run_dir,) = run_folders(tmp_path)
    assert "amplitude:\n  - 3.0" in (run_dir / ".hydra" / "config.yaml").read_text()


def test_help_is_fast_to_import():
    # heli --help must not import the numerics (numpy/scipy/pandas/hydra are imported lazily)
    code = "import sys; import heli_cli.cli.app; print(sorted(m for m in ('scipy','pandas','hydra','numba','rerun') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=os.environ | {"PYTHONDONTWRITEBYTECODE": "1"})
    assert out.stdout.strip() == "[]"
