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


def wait_for(condition, proc, timeout=180.0) -> None:
    """Poll ``condition`` (a state on disk) until it holds; fail if the process ends first or time runs out."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, "the sweep ended before the state was reached"
        assert time.monotonic() < deadline, "the state was not reached in time"
        time.sleep(0.02)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL])
def test_interrupted_sweep_resumes_to_the_uninterrupted_table(tmp_path, sig):
    """Stop the sweep while job 1 runs (job 0 done); every job is in the table, then resume completes it."""
    sweep_dir = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "heli_cli", "run", *ARGS, *SLOW, f"hydra.sweep.dir={sweep_dir}"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: list(sweep_dir.glob("0_*/metrics.json")) and list(sweep_dir.glob("1_*/.hydra/config.yaml")), proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    statuses = {p.parent.name: json.loads(p.read_text())["status"] for p in sweep_dir.glob("*/metrics.json")}
    assert statuses.get(next(iter(sweep_dir.glob("0_*"))).name) == "ok"
    assert set(statuses.values()) <= {"ok", "interrupted"} and list(statuses.values()).count("ok") < 3
    if sig != signal.SIGKILL:
        assert proc.returncode == 130, err
        assert "Traceback" not in err and "heli run --resume" in err.strip().splitlines()[-1]
        table = pd.read_parquet(sweep_dir / "metrics.parquet")
        assert len(table) == 3 and set(table["status"]) <= {"ok", "interrupted", "missing"}, table[["job", "status"]]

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
    wait_for(lambda: list(tmp_path.glob("outputs/runs/*/*/.hydra/config.yaml")), proc)
    proc.send_signal(signal.SIGTERM)  # the job is starting or simulating (40 s on numpy takes ~20 s)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err
    (metrics,) = tmp_path.glob("outputs/runs/*/*/metrics.json")
    assert json.loads(metrics.read_text())["status"] == "interrupted"
    assert not list(metrics.parent.glob("*.parquet")) and not list(metrics.parent.glob(".*.tmp"))
