"""A sweep stopped by SIGINT or SIGTERM keeps its finished jobs; resume completes the same table."""

import json
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

# the numpy RK4 over 3 s takes about 2 s per job: long enough to be interrupted mid-sweep
ARGS = ["-m", "case=1,2,3", "sim.T=3", "output.summary=false", "rerun.enabled=false"]
SLOW = ["sim.backend=numpy"]


def heli(cwd, *args, timeout=240):
    return subprocess.run([sys.executable, "-m", "heli_cli", "run", *args], cwd=cwd, capture_output=True, text=True, timeout=timeout)


def metric_columns(table: pd.DataFrame) -> pd.DataFrame:
    keep = [c for c in table.columns if c.split("_")[0] in ("rmse", "iae", "itae", "max", "min", "time", "violations", "saturated")]
    return table[["job", "status", *keep]].sort_values("job").reset_index(drop=True)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_sweep_resumes_to_the_uninterrupted_table(tmp_path, sig):
    sweep_dir = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "heli_cli", "run", *ARGS, *SLOW, f"hydra.sweep.dir={sweep_dir}"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(sweep_dir.glob("0_*/metrics.json")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "heli run --resume" in err.strip().splitlines()[-1]
    statuses = {p.parent.name: json.loads(p.read_text())["status"] for p in sweep_dir.glob("*/metrics.json")}
    assert statuses and set(statuses.values()) <= {"ok", "interrupted"} and "interrupted" in statuses.values()
    assert len([s for s in statuses.values() if s == "ok"]) < 3
    assert (sweep_dir / "metrics.parquet").is_file()

    resumed = heli(tmp_path, "--resume", str(sweep_dir))
    assert resumed.returncode == 0, resumed.stderr
    fresh = heli(tmp_path, *ARGS, *SLOW, f"hydra.sweep.dir={tmp_path / 'fresh'}")
    assert fresh.returncode == 0, fresh.stderr
    a = metric_columns(pd.read_parquet(sweep_dir / "metrics.parquet"))
    b = metric_columns(pd.read_parquet(tmp_path / "fresh" / "metrics.parquet"))
    assert list(a["status"]) == ["ok", "ok", "ok"]
    pd.testing.assert_frame_equal(a, b)


def test_interrupted_single_run_marks_its_folder(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "heli_cli", "run", "case=1", "sim.T=40", *SLOW, "rerun.enabled=false"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("outputs/runs/*/*/.hydra/config.yaml")) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err
    (metrics,) = tmp_path.glob("outputs/runs/*/*/metrics.json")
    assert json.loads(metrics.read_text())["status"] == "interrupted"
    assert not list(metrics.parent.glob("*.parquet")) and not list(metrics.parent.glob(".*.tmp"))
