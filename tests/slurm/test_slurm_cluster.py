"""Hydra multiruns through hydra-submitit-launcher against a real Slurm cluster.

Start one with `scripts/slurm-local up`. Without a reachable cluster the module is
skipped, except when CI=true: then a missing cluster is a failure.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PRESET = REPO / "conf" / "hydra" / "launcher" / "slurm_per_job.yaml"  # heli's plain-submitit preset (copied as slurm.yaml)

pytestmark = pytest.mark.slow  # a real cluster: CI brings one up and runs these with the other slow tests


def _cluster_problem() -> str | None:
    """None if `sinfo` reaches a cluster with a partition, else why not."""
    if shutil.which("sinfo") is None:
        return "`sinfo` is not installed"
    try:
        proc = subprocess.run(
            ["sinfo", "-h", "-o", "%P %a"], capture_output=True, text=True, timeout=20
        )
    except subprocess.TimeoutExpired:
        return "`sinfo` timed out after 20 s"
    if proc.returncode != 0:
        return f"`sinfo` failed: {proc.stderr.strip() or proc.stdout.strip()}"
    if not proc.stdout.strip():
        return "`sinfo` lists no partition"
    return None


_PROBLEM = _cluster_problem()
if _PROBLEM is not None:
    _MSG = f"no reachable Slurm cluster: {_PROBLEM} (start one: scripts/slurm-local up)"
    if os.environ.get("CI") == "true":
        pytest.fail(_MSG + " [CI=true: a missing cluster is a failure]", pytrace=False)
    pytest.skip(_MSG, allow_module_level=True)


def _default_partition() -> str:
    out = subprocess.run(
        ["sinfo", "-h", "-o", "%P"], capture_output=True, text=True, check=True
    ).stdout.split()
    defaults = [p.rstrip("*") for p in out if p.endswith("*")]
    return defaults[0] if defaults else out[0]


PARTITION = _default_partition()

APP = '''
import os
import pathlib
import time

import hydra


@hydra.main(version_base=None, config_path="conf", config_name="config")
def main(cfg):
    out = pathlib.Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    env = os.environ
    # an array task's id as scancel wants it: <array job>_<task>
    if "SLURM_ARRAY_JOB_ID" in env:
        job_id = f"{env['SLURM_ARRAY_JOB_ID']}_{env['SLURM_ARRAY_TASK_ID']}"
    else:
        job_id = env.get("SLURM_JOB_ID", "")
    (out / f"started_{cfg.x}").write_text(job_id)
    if cfg.x == cfg.fail_x:
        raise RuntimeError(f"planned failure for x={cfg.x}")
    if cfg.x == cfg.sleep_x:
        time.sleep(60)
    (out / f"result_{cfg.x}.txt").write_text(f"{cfg.x * 10}\\n")
    return cfg.x * 10


if __name__ == "__main__":
    main()
'''

CONFIG = """
x: 0
out_dir: ???
fail_x: -1
sleep_x: -1
"""


class App:
    """A tiny Hydra app in tmp_path, plus a unique Slurm job name for cleanup."""

    def __init__(self, root: Path):
        self.root = root
        self.out = root / "out"
        self.name = f"heli-test-{uuid.uuid4().hex[:8]}"
        (root / "conf" / "hydra" / "launcher").mkdir(parents=True)
        (root / "app.py").write_text(textwrap.dedent(APP))
        (root / "conf" / "config.yaml").write_text(CONFIG)
        shutil.copy(PRESET, root / "conf" / "hydra" / "launcher" / "slurm.yaml")

    def argv(self, *overrides: str, launcher: str = "submitit_slurm", multirun=True) -> list[str]:
        return [
            sys.executable,
            str(self.root / "app.py"),
            *(["-m"] if multirun else []),
            f"hydra/launcher={launcher}",
            f"hydra.launcher.partition={PARTITION}",
            f"hydra.launcher.name={self.name}",
            "hydra.launcher.timeout_min=5",
            "hydra.launcher.cpus_per_task=1",
            f"hydra.sweep.dir={self.root / 'multirun'}",
            f"out_dir={self.out}",
            *overrides,
        ]

    def run(self, *overrides: str, launcher="submitit_slurm", multirun=True, timeout=90.0):
        return subprocess.run(
            self.argv(*overrides, launcher=launcher, multirun=multirun),
            cwd=self.root,
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    def wait_for(self, name: str, timeout: float) -> Path:
        path = self.out / name
        end = time.monotonic() + timeout
        while not path.exists():
            if time.monotonic() > end:
                raise AssertionError(f"{path} did not appear within {timeout} s")
            time.sleep(0.2)
        return path

    def results(self) -> dict[int, str]:
        return {
            int(p.stem.split("_")[1]): p.read_text().strip()
            for p in self.out.glob("result_*.txt")
        }


@pytest.fixture
def app(tmp_path):
    a = App(tmp_path)
    yield a
    # never leave jobs of a test behind
    subprocess.run(["scancel", f"--name={a.name}"], capture_output=True, timeout=20)


def _explain(proc) -> str:
    return f"exit {proc.returncode}\n--- stdout\n{proc.stdout[-3000:]}\n--- stderr\n{proc.stderr[-3000:]}"


def test_sweep_of_three_jobs_writes_all_results(app):
    proc = app.run("x=1,2,3")
    assert proc.returncode == 0, _explain(proc)
    assert app.results() == {1: "10", 2: "20", 3: "30"}
    # each job ran under Slurm, and submitit kept its logs under the sweep dir
    job_ids = {app.wait_for(f"started_{x}", 1).read_text() for x in (1, 2, 3)}
    assert len(job_ids) == 3 and all(job_ids), job_ids
    assert list((app.root / "multirun" / ".submitit").glob("*/*_log.out"))


def test_preset_composes_to_slurm_launcher(app):
    proc = app.run(
        "x=1", "--cfg", "hydra", "-p", "hydra.launcher", "--resolve",
        launcher="slurm", multirun=False, timeout=60,
    )
    assert proc.returncode == 0, _explain(proc)
    cfg = proc.stdout
    assert "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher" in cfg
    for line in (f"partition: {PARTITION}", "timeout_min: 5", "cpus_per_task: 1",
                 "nodes: 1", "tasks_per_node: 1", "array_parallelism: 16"):
        assert line in cfg, cfg
    assert f"submitit_folder: {app.root / 'multirun'}/.submitit/%j" in cfg, cfg


def test_failing_job_is_reported_and_others_finish(app):
    # through the preset, so it is exercised on the cluster too
    proc = app.run("x=1,2,3", "fail_x=2", launcher="slurm")
    assert proc.returncode != 0, _explain(proc)
    assert "planned failure for x=2" in proc.stdout + proc.stderr, _explain(proc)
    # the multirun stops at the first failed result; the other jobs still complete
    for x in (1, 3):
        app.wait_for(f"result_{x}.txt", 30)
    assert app.results() == {1: "10", 3: "30"}


def test_cancelled_job_fails_the_multirun_instead_of_hanging(app):
    proc = subprocess.Popen(
        app.argv("x=1,2,3", "sleep_x=2"),
        cwd=app.root,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        job_id = app.wait_for("started_2", 60).read_text().strip()
        assert job_id, "job x=2 did not see SLURM_JOB_ID"
        t0 = time.monotonic()
        subprocess.run(["scancel", job_id], check=True, timeout=20)
        stdout, stderr = proc.communicate(timeout=90)
        elapsed = time.monotonic() - t0
    except BaseException:
        proc.kill()
        proc.communicate()
        raise
    output = stdout + stderr
    assert proc.returncode != 0, output[-3000:]
    assert "CANCELLED" in output, output[-3000:]
    last = [line for line in output.splitlines() if "CANCELLED" in line][:1]
    print(f"multirun exited {proc.returncode} {elapsed:.1f} s after scancel: {last}")
    for x in (1, 3):
        app.wait_for(f"result_{x}.txt", 30)
    assert "2" not in {str(k) for k in app.results()}
