"""heli changes only what heli made: folders, run folders, figures, tables and stores that are not its own stay as they are.

A folder is heli's by the mark its metrics.json carries (the config hash of its own
``.hydra/config.yaml``); a foreign one is made here as another program would leave it.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from in_process import heli_main

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)


def tree(root: Path) -> dict:
    """Every entry under ``root`` (links not followed): relative path -> (size, mtime_ns, bytes of a small file)."""
    out = {}
    for here, dirs, files in os.walk(root):
        for name in dirs + files:
            p = Path(here) / name
            st = os.lstat(p)
            content = p.read_bytes() if p.is_file() and not p.is_symlink() and st.st_size < 1 << 16 else None
            out[str(p.relative_to(root))] = (st.st_size, st.st_mtime_ns, content)
    return out


@pytest.fixture(scope="module")
def made_run(tmp_path_factory):
    """One heli run (0.05 s, with its recording), made once; tests copy it."""
    base = tmp_path_factory.mktemp("owned_run")
    done = heli_main("run", "sim.T=0.05", f"hydra.run.dir={base / 'run'}", cwd=base)
    assert done.returncode == 0, done.stderr
    assert (base / "run" / "recording.rrd").is_file() and (base / "run" / "timeseries.parquet").is_file()
    return base / "run"


def foreign_job(folder: Path, status: str) -> Path:
    """A job folder of another Hydra application: its own snapshot and metrics.json, files named as heli's."""
    (folder / ".hydra").mkdir(parents=True)
    (folder / ".hydra" / "config.yaml").write_text("model:\n  lr: 0.001\n  layers: 4\n")
    (folder / ".hydra" / "hydra.yaml").write_text("hydra:\n  job:\n    name: train\n")
    (folder / ".hydra" / "overrides.yaml").write_text("- model.lr=0.001\n")
    (folder / "metrics.json").write_text(json.dumps({"status": status}))
    (folder / "recording.rrd").write_bytes(b"the user's own recording")
    (folder / "timeseries.parquet").write_bytes(b"the user's own data")
    return folder


# --- a refused run folder leaves no folder it made ----------------------------------------------------

@pytest.mark.parametrize("key", ["hydra.run.dir", "hydra.sweep.dir"])
def test_a_refused_run_folder_through_dotdot_leaves_none_of_the_folders_it_made(tmp_path, key):
    (tmp_path / "pre").mkdir()
    (tmp_path / "pre" / "mine.txt").write_text("the user's")
    sweep = ["-m", "case=1,2"] if key == "hydra.sweep.dir" else []
    done = heli_main("run", *sweep, "sim.T=0.05", f"{key}=newa/newb/../../pre", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "is not empty" in done.stderr and "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pre"]
    assert sorted(p.name for p in (tmp_path / "pre").iterdir()) == ["mine.txt"]


def test_a_run_folder_under_a_file_through_dotdot_leaves_none_of_the_folders_it_made(tmp_path):
    (tmp_path / "afile").write_text("the user's")
    done = heli_main("run", "sim.T=0.05", "hydra.run.dir=newa/../afile/run", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert "hydra.run.dir" in done.stderr and "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


# --- heli clean: only heli's run folders --------------------------------------------------------------

def test_clean_leaves_a_hand_written_ok_metrics_json_and_its_files_alone(tmp_path):
    folder = tmp_path / "mine" / "run"
    folder.mkdir(parents=True)
    (folder / "metrics.json").write_text('{"status": "ok"}')
    (folder / "recording.rrd").write_bytes(b"the user's own recording")
    (folder / "timeseries.parquet").write_bytes(b"the user's own data")
    before = tree(tmp_path)
    done = heli_main("clean", str(tmp_path / "mine"), "--recordings", "--timeseries", "--yes", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "nothing to remove" in done.stdout and "no heli mark" in done.stderr
    assert tree(tmp_path) == before


def test_clean_failed_leaves_a_foreign_hydra_job_folder_whole(tmp_path):
    foreign_job(tmp_path / "multirun" / "0", "error")
    before = tree(tmp_path)
    done = heli_main("clean", str(tmp_path / "multirun"), "--failed", "--recordings", "--yes", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "nothing to remove" in done.stdout and "not a run folder heli wrote" in done.stderr
    assert tree(tmp_path) == before


def test_clean_leaves_a_heli_metrics_json_copied_beside_another_snapshot_alone(made_run, tmp_path):
    folder = foreign_job(tmp_path / "runs" / "0", "ok")
    shutil.copy(made_run / "metrics.json", folder / "metrics.json")  # heli's mark, not this snapshot's hash
    before = tree(tmp_path)
    done = heli_main("clean", str(tmp_path / "runs"), "--recordings", "--timeseries", "--yes", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "is not that of its .hydra/config.yaml" in done.stderr
    assert tree(tmp_path) == before


def test_clean_still_removes_from_heli_run_folders(made_run, tmp_path):
    run = tmp_path / "outputs" / "run"
    shutil.copytree(made_run, run)
    foreign_job(tmp_path / "outputs" / "theirs", "error")
    done = heli_main("clean", str(tmp_path / "outputs"), "--recordings", "--failed", "--yes", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert not (run / "recording.rrd").exists() and (run / "metrics.json").is_file()
    assert (tmp_path / "outputs" / "theirs" / "recording.rrd").is_file()


# --- heli table --save: only heli's sweeps ------------------------------------------------------------

def test_table_save_leaves_a_foreign_sweeps_own_table_alone(tmp_path):
    sweep = tmp_path / "multirun"
    for num in range(2):
        foreign_job(sweep / str(num), "ok")
    (sweep / "multirun.yaml").write_text("hydra:\n  job:\n    name: train\n")
    (sweep / "metrics.csv").write_text("lr,accuracy\n0.001,0.93\n")
    before = tree(tmp_path)
    done = heli_main("table", str(sweep), "--save", "-f", "csv", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("heli: error: --save:") and "not a sweep heli made" in done.stderr
    assert done.stderr.count("\n") == 1
    assert tree(tmp_path) == before


# --- heli plot: the default figure name replaces only heli's own figure --------------------------------

def test_plot_without_out_does_not_replace_a_users_figure_of_that_name(made_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(made_run, run)
    first = heli_main("plot", str(run), "--format", "png,pdf,svg", "--dpi", "50", cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    again = heli_main("plot", str(run), "--format", "pdf", "--dpi", "50", cwd=tmp_path)  # heli's own: replaced
    assert again.returncode == 0 and again.stdout == f"{run / 'figure2.pdf'}\n", again.stderr
    (run / "figure2.pdf").write_bytes(b"%PDF-1.4 the user's own figure 2")
    before = tree(tmp_path)
    done = heli_main("plot", str(run), "--format", "png,pdf", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("heli: error: --out:") and "heli did not write it" in done.stderr
    assert done.stderr.count("\n") == 1
    assert tree(tmp_path) == before  # nothing written, not even the PNG
    from heli_cli.sinks.figures import made_by_heli

    assert made_by_heli(run / "figure2.png") and made_by_heli(run / "figure2.svg")


def test_plot_without_out_does_not_write_through_a_symlink_at_the_default_name(made_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(made_run, run)
    (tmp_path / "thesis.png").write_bytes(b"the user's own image")
    (run / "figure2.png").symlink_to(tmp_path / "thesis.png")
    done = heli_main("plot", str(run), "--format", "png", cwd=tmp_path)
    assert done.returncode == 2 and "heli did not write it" in done.stderr
    assert (tmp_path / "thesis.png").read_bytes() == b"the user's own image"


# --- heli export mlflow: only an MLflow store, and every run exported whole -------------------------------

def needs_mlflow():
    pytest.importorskip("mlflow")
    pytest.importorskip("sqlalchemy")
    os.environ["MLFLOW_DISABLE_TELEMETRY"] = "true"
    from mlflow.tracking import MlflowClient

    return MlflowClient


def _users_database(db: Path) -> None:
    import sqlite3

    con = sqlite3.connect(db)
    con.execute("CREATE TABLE patients (id INTEGER PRIMARY KEY, name TEXT)")
    con.execute("INSERT INTO patients (name) VALUES ('A. Smith')")
    con.commit()
    con.close()


@pytest.mark.parametrize("make, why", [(_users_database, "is a database that is not an MLflow store (tables: patients)"),
                                       (lambda db: db.write_text("my notes\n" * 200), "cannot be read as a SQLite database")])
def test_export_refuses_a_sqlite_file_that_is_not_empty_and_not_mlflows(made_run, tmp_path, make, why):
    needs_mlflow()
    db = tmp_path / "user.db"
    make(db)
    before = tree(tmp_path)
    done = heli_main("export", "mlflow", str(made_run), "--tracking-uri", f"sqlite:///{db}", cwd=tmp_path)
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith("heli: error: --tracking-uri:") and why in done.stderr, done.stderr
    assert done.stderr.count("\n") == 1
    assert tree(tmp_path) == before


@pytest.mark.parametrize("stop, code", [(KeyboardInterrupt, 130), (OSError, 1)])
def test_an_export_stopped_during_the_upload_is_done_again_whole(made_run, tmp_path, monkeypatch, stop, code):
    import hashlib

    MlflowClient = needs_mlflow()
    run = tmp_path / "run"
    shutil.copytree(made_run, run)
    uri = (tmp_path / "mlruns").as_uri()  # a folder store: no schema migrations to wait for
    real = MlflowClient.log_artifact

    def stopped(self, run_id, local_path, artifact_path=None):
        if Path(local_path).name == "recording.rrd":  # a kill (or a full disk) midway through the artifacts
            raise stop("stopped during the upload")
        return real(self, run_id, local_path, artifact_path)

    monkeypatch.setattr(MlflowClient, "log_artifact", stopped)
    first = heli_main("export", "mlflow", str(run), "-t", uri, cwd=tmp_path)
    assert first.returncode == code, first.stderr
    monkeypatch.setattr(MlflowClient, "log_artifact", real)
    again = heli_main("export", "mlflow", str(run), "-t", uri, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "exported 1 MLflow run(s)" in again.stdout and "already there" not in again.stdout
    client = MlflowClient(tracking_uri=uri)
    runs = client.search_runs([client.get_experiment_by_name("heli").experiment_id])
    assert len(runs) == 1  # the stopped export's run is gone
    (done,) = runs
    assert done.info.status == "FINISHED"
    assert done.data.tags["heli.record"] == hashlib.sha256((run / "metrics.json").read_bytes()).hexdigest()[:16]
    files = {f.path: f.file_size for f in client.list_artifacts(done.info.run_id)}
    assert files["recording.rrd"] == os.path.getsize(run / "recording.rrd") and "metrics.json" in files
    assert heli_main("export", "mlflow", str(run), "-t", uri, cwd=tmp_path).stdout.endswith("1 already there\n")


# --- every metrics.json heli writes carries its mark ----------------------------------------------------

def test_a_job_that_failed_before_its_plan_or_was_stopped_before_it_began_is_still_heli_s(made_run, tmp_path, compose_cfg):
    from omegaconf import OmegaConf

    from heli_cli.launch.job import execute, mark_interrupted
    from heli_cli.sinks.run_folder import read_metrics
    from heli_cli.tables.owned import job_problem

    stopped = tmp_path / "stopped"
    shutil.copytree(made_run, stopped)
    (stopped / "metrics.json").unlink()
    mark_interrupted(stopped)
    assert read_metrics(stopped)["status"] == "interrupted" and job_problem(stopped, read_metrics(stopped)) is None

    cfg = compose_cfg("sim.dt=-1")  # composes, but its plan is refused
    failed = tmp_path / "failed"
    (failed / ".hydra").mkdir(parents=True)
    (failed / ".hydra" / "config.yaml").write_text(OmegaConf.to_yaml(cfg))  # the snapshot, as Hydra writes it
    payload = execute(cfg, failed, ["sim.dt=-1"])
    assert payload["status"] == "error" and "sim.dt" in payload["error"]
    assert job_problem(failed, read_metrics(failed)) is None
