"""Real multiruns through Hydra (short horizons): launchers, folder names, failures, resume."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app

SHORT = "sim.T=0.3"


def heli(*args: str):
    return CliRunner().invoke(app, list(args))


def jobs_of(sweep: Path) -> list[Path]:
    return sorted((p for p in sweep.iterdir() if p.is_dir() and not p.name.startswith(".")),
                  key=lambda p: int(p.name.split("_", 1)[0]))


def metrics_json(job: Path) -> dict:
    return json.loads((job / "metrics.json").read_text())


def assert_table_matches_jobs(sweep: Path, n: int) -> pd.DataFrame:
    """metrics.parquet has one row per job folder, holding what each job's metrics.json says."""
    table = pd.read_parquet(sweep / "metrics.parquet")
    jobs = jobs_of(sweep)
    assert len(jobs) == n and len(table) == n
    for (_, row), job in zip(table.iterrows(), jobs):
        payload = metrics_json(job)
        assert row["status"] == payload["status"]
        assert Path(row["path"]).name == job.name
        for key, value in payload["metrics"].items():
            if key == "status":
                continue
            got = row[key]
            if value is None:
                assert pd.isna(got), key
            else:
                assert got == pytest.approx(value, rel=0, abs=0), key
    csv = pd.read_csv(sweep / "metrics.csv")
    assert list(csv.columns) == list(table.columns) and len(csv) == n
    return table


def test_basic_launcher_sweep_writes_table_with_overrides_then_metrics(in_tmp):
    result = heli("run", "-m", "case=1,2", SHORT, "hydra.sweep.dir=sw")
    assert result.exit_code == 0, result.output
    sweep = in_tmp / "sw"
    table = assert_table_matches_jobs(sweep, 2)
    cols = list(table.columns)
    assert cols[:4] == ["sweep", "job", "case", "sim.T"] or cols[:4] == ["sweep", "job", "sim.T", "case"]
    assert cols.index("status") < cols.index("rmse_z1_1") < cols.index("wall_time_s")
    assert table["case"].tolist() == [1, 2] and table["job"].tolist() == [0, 1]
    assert table["sim.T"].tolist() == [0.3, 0.3] and table["t_end"].tolist() == pytest.approx([0.3, 0.3])
    # every per-axis metric for both axes
    from heli_cli.metrics.labels import HEADLINE

    for name in HEADLINE:
        assert {f"{name}_1", f"{name}_2"} <= set(cols)
    assert not list(sweep.rglob("*.tmp")), "a temporary file was left behind"
    assert "2 ok" in result.output
    # the table is rebuilt from the job folders after it was deleted
    for name in ("metrics.parquet", "metrics.csv"):
        (sweep / name).unlink()
    assert heli("table", "sw", "--save", "-f", "csv").exit_code == 0
    pd.testing.assert_frame_equal(pd.read_parquet(sweep / "metrics.parquet"), table)


def test_metrics_json_carries_provenance_and_the_config_hash_of_the_saved_config(in_tmp):
    from omegaconf import OmegaConf

    from heli_cli.launch.job import config_hash

    assert heli("run", "-m", "case=3", SHORT, "hydra.sweep.dir=sw").exit_code == 0
    job = jobs_of(in_tmp / "sw")[0]
    payload = metrics_json(job)
    assert payload["status"] == "ok" and payload["error"] is None
    assert payload["overrides"] == ['case="3"', SHORT]
    prov = payload["provenance"]
    import hydra
    import numpy
    import scipy

    assert (prov["numpy"], prov["scipy"], prov["hydra"]) == (numpy.__version__, scipy.__version__, hydra.__version__)
    assert prov["seeds"] == {"rbf": 0}
    assert {"git_commit", "git_dirty", "heli_version", "python"} <= set(prov)
    assert payload["wall_time_s"] > 0
    # the hash is of the resolved job config: recompute it from the .hydra snapshot
    assert prov["config_hash"] == config_hash(OmegaConf.load(job / ".hydra" / "config.yaml"))


def test_job_folders_are_readable_and_path_safe_with_slashes_and_lists(in_tmp):
    result = heli("run", "-m", "controller/nominal=paper,same", "initial.x1=[0.1,0.2]", SHORT, "hydra.sweep.dir=sw")
    assert result.exit_code == 0, result.output
    names = [p.name for p in jobs_of(in_tmp / "sw")]
    assert len(names) == 2
    for name in names:
        assert all(c.isascii() and (c.isalnum() or c in "._=,+-") for c in name), name
        assert "initial.x1=0.1_0.2" in name
    assert "controller-nominal=paper" in names[0] and "controller-nominal=same" in names[1]
    table = pd.read_parquet(in_tmp / "sw" / "metrics.parquet")
    assert table["controller/nominal"].tolist() == ["paper", "same"]
    assert table["initial.x1"].tolist() == ["[0.1,0.2]"] * 2


def test_joblib_launcher_two_workers(in_tmp):
    result = heli("run", "-m", "case=1,2", SHORT, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "hydra.sweep.dir=sw")
    assert result.exit_code == 0, result.output
    table = assert_table_matches_jobs(in_tmp / "sw", 2)
    assert (table["status"] == "ok").all()


def test_submitit_local_launcher(in_tmp):
    result = heli("run", "-m", "case=1,2", SHORT, "hydra/launcher=submitit_local", "hydra.sweep.dir=sw")
    assert result.exit_code == 0, result.output
    table = assert_table_matches_jobs(in_tmp / "sw", 2)
    assert (table["status"] == "ok").all()
    assert (in_tmp / "sw" / ".submitit").is_dir()


def test_launcher_presets_compose():
    from hydra import compose, initialize_config_module

    from heli_cli.config.schema import register

    register()
    with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
        par = compose("config", ["hydra/launcher=local_parallel"], return_hydra_config=True).hydra.launcher
        slurm = compose("config", ["hydra/launcher=slurm", "hydra.sweep.dir=/x/sw"], return_hydra_config=True).hydra.launcher
    assert par._target_.endswith("JoblibLauncher") and par.n_jobs == -1
    assert slurm._target_.endswith("SlurmLauncher")
    for key in ("partition", "timeout_min", "cpus_per_task", "mem_gb", "array_parallelism", "submitit_folder"):
        assert key in slurm
    assert slurm.submitit_folder == "/x/sw/.submitit/%j"  # inside the sweep folder


def test_a_failing_job_does_not_stop_the_sweep_and_resume_reruns_only_it(in_tmp, monkeypatch, fail_variant):
    fail_variant("no_blf")  # case 2
    result = heli("run", "-m", "case=1,2,3", SHORT, "hydra.sweep.dir=sw")
    assert result.exit_code == 1
    assert "1 of 3 job(s) failed" in result.output and "planned failure" in result.output
    sweep = in_tmp / "sw"
    table = pd.read_parquet(sweep / "metrics.parquet")
    assert table["status"].tolist() == ["ok", "error", "ok"]
    assert "RuntimeError: planned failure" in table.loc[1, "error"]
    assert math.isnan(table.loc[1, "rmse_z1_1"]) and table.loc[0, "rmse_z1_1"] > 0
    done = {j.name: (j / "metrics.json").read_bytes() for j in jobs_of(sweep)}
    stamps = {j.name: (j / "metrics.json").stat().st_mtime_ns for j in jobs_of(sweep)}

    monkeypatch.undo()
    result = heli("run", "--resume", str(sweep))
    assert result.exit_code == 0, result.output
    after = jobs_of(sweep)
    assert len(after) == 3
    for job in after:
        if job.name.startswith("1_"):
            assert metrics_json(job)["status"] == "ok"
        else:  # untouched: same bytes, same modification time
            assert (job / "metrics.json").read_bytes() == done[job.name]
            assert (job / "metrics.json").stat().st_mtime_ns == stamps[job.name]
    assert pd.read_parquet(sweep / "metrics.parquet")["status"].tolist() == ["ok"] * 3
    assert "skipped" in result.output


def test_resume_runs_a_job_that_never_finished(in_tmp):
    assert heli("run", "-m", "disturbance.scale=0.5,1", SHORT, "hydra.sweep.dir=sw").exit_code == 0
    first, second = jobs_of(in_tmp / "sw")
    (second / "metrics.json").unlink()
    table = heli("table", "sw", "-c", "status", "-f", "csv")
    assert table.stdout.split() == ["status", "ok", "missing"]
    before = (first / "metrics.json").stat().st_mtime_ns
    result = heli("run", "--resume", "sw", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2")
    assert result.exit_code == 0, result.output
    assert metrics_json(second)["status"] == "ok"
    assert (first / "metrics.json").stat().st_mtime_ns == before


def test_finished_needs_a_result_and_the_same_config(tmp_path):
    from omegaconf import OmegaConf

    from heli_cli.launch.job import config_hash, finished

    cfg = OmegaConf.create({"a": 1})
    other = OmegaConf.create({"a": 2})
    assert finished(cfg, tmp_path) is None
    for status, expected in (("ok", True), ("diverged", True), ("barrier_crossed", True), ("error", False)):
        (tmp_path / "metrics.json").write_text(json.dumps({"status": status, "provenance": {"config_hash": config_hash(cfg)}}))
        assert (finished(cfg, tmp_path) is not None) is expected, status
        assert finished(other, tmp_path) is None


def test_diverged_is_a_result_not_a_failure(in_tmp):
    result = heli("run", "-m", "sim.divergence_threshold=1e-3,1e6", "sim.T=0.2", "hydra.sweep.dir=sw")
    assert result.exit_code == 0, result.output
    table = pd.read_parquet(in_tmp / "sw" / "metrics.parquet")
    assert table["status"].tolist() == ["diverged", "ok"]


def test_bad_resume_folder_is_one_line_exit_2(in_tmp):
    result = heli("run", "--resume", "nowhere")
    assert result.exit_code == 2
    assert result.stderr.strip().count("\n") == 0 and "--resume" in result.stderr
    (in_tmp / "nowhere").mkdir()
    (in_tmp / "nowhere" / "multirun.yaml").write_text("hydra: {overrides: {task: [case=1], hydra: []}}\n")
    result = heli("run", "--resume", "nowhere", "case=2")
    assert result.exit_code == 2 and "only hydra settings" in result.stderr


@pytest.mark.parametrize("bad, word", [
    ("hydra/launcher=nope", "hydra/launcher=nope: unknown option; allowed: basic, joblib, local_parallel, slurm"),
    ("hydra.launcher.n_jobs=2", "hydra.launcher.n_jobs"),  # the basic launcher has no n_jobs
])
def test_bad_hydra_settings_are_refused_before_anything_runs(in_tmp, bad, word):
    result = heli("run", "-m", "case=1,2", SHORT, bad)
    assert result.exit_code == 2
    assert word in result.stderr and result.stderr.count("\n") == 1
    assert not (in_tmp / "outputs").exists()


def test_the_hydra_callback_alone_writes_the_sweep_table(in_tmp, monkeypatch):
    """Without the CLI (hydra_task called directly), on_multirun_end writes the table."""
    import sys

    from heli_cli.launch import task as hydra_app

    monkeypatch.setattr(sys, "argv", ["heli", "-m", 'case="1"', "sim.T=0.2", f"hydra.sweep.dir={in_tmp / 'sw'}"])
    hydra_app.hydra_task()
    table = assert_table_matches_jobs(in_tmp / "sw", 1)
    assert table["case"].tolist() == [1]


def test_heli_run_m_builds_the_sweep_table_once(in_tmp, monkeypatch):
    """``heli run -m`` writes the table after the multirun whatever happened, so Hydra's callback leaves it
    (a long sweep's table is built once); the table is that of the jobs."""
    import heli_cli.tables.sweep_table as sweep_table

    built = []
    real = sweep_table.write_sweep_table

    def counting(sweep_dir):
        built.append(str(sweep_dir))
        return real(sweep_dir)

    monkeypatch.setattr(sweep_table, "write_sweep_table", counting)
    result = CliRunner().invoke(app, ["run", "-m", "controller.rbf.seed=0,1", "sim.T=0.05", "output.summary=false",
                                      "hydra.sweep.dir=sw"])
    assert result.exit_code == 0, result.output
    assert len(built) == 1
    assert_table_matches_jobs(in_tmp / "sw", 2)
