"""heli sweeps on a real Slurm cluster through the `slurm` launcher preset (submitit).

Needs a cluster (scripts/slurm-local up); skipped without one, except under CI=true.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import uuid

import pandas as pd
import pytest

from test_slurm_cluster import PARTITION  # noqa: F401  (importing it applies the cluster skip/fail rule)

pytestmark = pytest.mark.slow  # a real cluster: CI brings one up and runs these with the other slow tests

COMMON = ["sim.T=0.5", "rerun.enabled=false", "output.summary=false"]


def heli(cwd, *args, timeout=180):
    return subprocess.run([sys.executable, "-m", "heli_cli", "run", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=os.environ | {"PYTHONUNBUFFERED": "1"})


def slurm(name):
    return ["hydra/launcher=slurm", f"hydra.launcher.partition={PARTITION}", f"hydra.launcher.name={name}",
            "hydra.launcher.timeout_min=5", "hydra.launcher.mem_gb=1"]


def metrics_only(table: pd.DataFrame) -> pd.DataFrame:
    drop = {"sweep", "path", "wall_time_s", "config_hash", "git_commit", "git_dirty"}
    keep = [c for c in table.columns if c not in drop and not c.startswith("seed_")]
    return table[keep].sort_values("job").reset_index(drop=True)


@pytest.fixture
def name():
    job_name = f"heli-{uuid.uuid4().hex[:8]}"
    yield job_name
    subprocess.run(["scancel", f"--name={job_name}"], capture_output=True, timeout=20)


def test_three_cases_on_slurm_give_the_joblib_table(tmp_path, name):
    on_slurm = heli(tmp_path, "-m", "case=1,2,3", *COMMON, *slurm(name), f"hydra.sweep.dir={tmp_path / 'slurm'}")
    assert on_slurm.returncode == 0, on_slurm.stdout + on_slurm.stderr
    local = heli(tmp_path, "-m", "case=1,2,3", *COMMON, "hydra/launcher=local_parallel", f"hydra.sweep.dir={tmp_path / 'joblib'}")
    assert local.returncode == 0, local.stderr
    a = pd.read_parquet(tmp_path / "slurm" / "metrics.parquet")
    b = pd.read_parquet(tmp_path / "joblib" / "metrics.parquet")
    assert list(a["status"]) == ["ok", "ok", "ok"]
    pd.testing.assert_frame_equal(metrics_only(a), metrics_only(b))
    assert list((tmp_path / "slurm" / ".submitit").glob("*/*_log.out"))  # the jobs ran under Slurm


def test_a_cancelled_heli_job_is_reported_and_does_not_hang(tmp_path, name):
    # job 0 is quick (compiled), job 1 slow (numpy RK4, about a minute): cancel job 1 while it runs
    sweep = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "heli_cli", "run", "-m", "case=1", "sim.backend=numba,numpy", "sim.T=80",
                             "rerun.enabled=false", "output.summary=false", *slurm(name), f"hydra.sweep.dir={sweep}"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90
        job_id = ""
        while time.monotonic() < deadline and not job_id:
            if (sweep / "1_case=1,sim.T=80,sim.backend=numpy").is_dir() or list(sweep.glob("1_*")):
                out = subprocess.run(["squeue", "-h", f"--name={name}", "-t", "RUNNING", "-o", "%i"],
                                     capture_output=True, text=True, timeout=20).stdout.split()
                job_id = next((j for j in out if j.endswith("_1")), "")
            time.sleep(0.3)
        assert job_id, "the slow job did not start"
        subprocess.run(["scancel", job_id], check=True, timeout=20)
        started = time.monotonic()
        _, err = proc.communicate(timeout=120)
        elapsed = time.monotonic() - started
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    assert proc.returncode != 0 and "Traceback" not in err.splitlines()[-1]
    table = pd.read_parquet(sweep / "metrics.parquet").sort_values("job")
    statuses = dict(zip(table["job"], table["status"]))
    assert statuses[0] == "ok" and statuses[1] in ("missing", "interrupted", "error"), statuses
    assert json.loads(next(sweep.glob("0_*/metrics.json")).read_text())["status"] == "ok"
    print(f"heli sweep exited {proc.returncode} {elapsed:.1f} s after scancel; last line: {err.strip().splitlines()[-1]}")


def test_a_600_job_sweep_in_grouped_tasks_gives_the_local_batched_table(tmp_path, name):
    """600 short jobs in 10 array tasks of 60 (hydra.launcher.jobs_per_task), against the same sweep run locally."""
    sweep = ["-m", "controller.rbf.seed=range(0,600)", "sim.T=0.05", "rerun.enabled=false", "output.summary=false"]
    started = time.monotonic()
    on_slurm = heli(tmp_path, *sweep, *slurm(name), "hydra.launcher.jobs_per_task=60", "hydra.launcher.timeout_min=10",
                    f"hydra.sweep.dir={tmp_path / 'slurm'}", timeout=900)
    wall = time.monotonic() - started
    assert on_slurm.returncode == 0, on_slurm.stdout[-2000:] + on_slurm.stderr[-2000:]
    local = heli(tmp_path, *sweep, "hydra/launcher=batched", f"hydra.sweep.dir={tmp_path / 'local'}", timeout=900)
    assert local.returncode == 0, local.stderr[-2000:]
    a = pd.read_parquet(tmp_path / "slurm" / "metrics.parquet")
    b = pd.read_parquet(tmp_path / "local" / "metrics.parquet")
    assert len(a) == 600 and set(a["status"]) == {"ok"}
    pd.testing.assert_frame_equal(metrics_only(a), metrics_only(b))
    tasks = {p.name.split("_log")[0] for p in (tmp_path / "slurm" / ".submitit").glob("*/*_log.out")}
    assert len(tasks) == 10, sorted(tasks)  # 600 jobs / 60 per task
    print(f"600 jobs on Slurm in {len(tasks)} array tasks: {wall:.1f} s wall (sweep command as a whole)")
