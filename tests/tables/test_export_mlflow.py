"""``heli export mlflow``: a real sweep into a real local MLflow store, read back with MLflow's own client.

The values are checked against the run folders read independently (overrides.yaml,
metrics.json, the files' bytes), not against heli's exporter. mlflow is in the
``test`` extra; without it only the tests that need no mlflow run.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import socket
import sys
import threading
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.sinks.files import write_json
from heli_cli.sinks.run_folder import read_payload

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)

RUNNER = CliRunner()


def heli(*args):
    return RUNNER.invoke(app, [str(a) for a in args])


def needs_mlflow():
    pytest.importorskip("mlflow")
    pytest.importorskip("sqlalchemy")
    os.environ["MLFLOW_DISABLE_TELEMETRY"] = "true"
    from mlflow.tracking import MlflowClient

    return MlflowClient


@pytest.fixture(scope="module")
def made_sweep(tmp_path_factory):
    base = tmp_path_factory.mktemp("mlflow_sweep")
    with contextlib.chdir(base):
        result = heli("run", "-m", "case=1,2", "sim.T=0.05", "disturbance.scale=0.5", f"hydra.sweep.dir={base / 'sw'}")
        assert result.exit_code == 0, result.output
        job = sorted((base / "sw").glob("0_*"))[0]
        plotted = heli("plot", job, "--format", "png")
        assert plotted.exit_code == 0, plotted.output
    return base / "sw"


@pytest.fixture
def sweep(made_sweep, tmp_path):
    copy = tmp_path / "sw"
    shutil.copytree(made_sweep, copy)
    return copy


@pytest.fixture(scope="module")
def empty_db(tmp_path_factory):
    """A new SQLite store, made once (MLflow's schema migrations take seconds); tests copy it."""
    MlflowClient = needs_mlflow()
    db = tmp_path_factory.mktemp("mlflow_db") / "empty.db"
    MlflowClient(tracking_uri=f"sqlite:///{db}").search_experiments()
    return db


def new_store(empty_db, folder) -> str:
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(empty_db, folder / "mlflow.db")
    return f"sqlite:///{folder / 'mlflow.db'}"


def jobs(sweep):
    return sorted(p for p in sweep.iterdir() if p.is_dir() and not p.name.startswith("."))


def runs_of(client, name):
    experiment = client.get_experiment_by_name(name)
    return {r.info.run_name: r for r in client.search_runs([experiment.experiment_id])}


def expected_params(job) -> dict:
    """The job's overrides as written in .hydra/overrides.yaml, quotes dropped."""
    overrides = yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text())
    return {k: v.strip('"') for k, v in (o.split("=", 1) for o in overrides)}


def flat_leaves(node, prefix="") -> dict:
    """A config's leaves as ``{"sim.T": "0.05"}``, lists and scalars written as an override writes them."""
    def text(value):
        if isinstance(value, bool):
            return "true" if value else "false"
        if value is None:
            return "null"
        if isinstance(value, list):
            return "[" + ",".join(text(v) for v in value) + "]"
        return str(value)

    out = {}
    for key, value in node.items():
        if isinstance(value, dict) and value:
            out.update(flat_leaves(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = text(value)
    return out


def test_a_sweep_lands_in_a_sqlite_store_without_any_socket_or_thread(sweep, tmp_path, monkeypatch, empty_db):
    MlflowClient = needs_mlflow()
    uri = new_store(empty_db, tmp_path / "store")
    failing = jobs(sweep)[1]
    payload = read_payload(failing / "metrics.json")
    payload.update(status="error", error="OSError: disk full")
    write_json(failing / "metrics.json", payload)

    def refuse(*args, **kwargs):
        raise AssertionError("heli export opened a network connection or server socket")

    for method in ("bind", "listen", "connect", "connect_ex"):
        monkeypatch.setattr(socket.socket, method, refuse)
    threads = {t.ident for t in threading.enumerate()}
    result = heli("export", "mlflow", sweep, "--tracking-uri", uri, "--experiment", "cases")
    assert result.exit_code == 0, result.output
    assert "exported 3 MLflow run(s)" in result.output
    assert not [t for t in threading.enumerate() if t.ident not in threads and t.is_alive() and not t.daemon]
    monkeypatch.undo()

    client = MlflowClient(tracking_uri=uri)
    runs = runs_of(client, "cases")
    parent = runs.pop("/".join(sweep.parts[-2:]))
    assert parent.data.tags["heli.kind"] == "sweep" and parent.data.metrics["n_failed"] == 1.0
    assert {f.path for f in client.list_artifacts(parent.info.run_id)} >= {"metrics.csv", "metrics.parquet", "multirun.yaml"}
    assert sorted(runs) == [j.name for j in jobs(sweep)]
    for job in jobs(sweep):
        run = runs[job.name]
        recorded = json.loads((job / "metrics.json").read_text())
        assert expected_params(job).items() <= run.data.params.items()
        config = flat_leaves(yaml.safe_load((job / ".hydra" / "config.yaml").read_text()))
        overridden = {k for k in expected_params(job)}
        assert {k: v for k, v in run.data.params.items() if k not in overridden} == {
            k: v for k, v in config.items() if k not in overridden}  # every resolved key, flattened
        assert run.data.tags["mlflow.parentRunId"] == parent.info.run_id
        assert run.data.tags["heli.status"] == recorded["status"]
        assert run.info.status == ("FAILED" if job == failing else "FINISHED")
        numbers = {k: v for k, v in recorded["metrics"].items()
                   if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)}
        assert numbers and all(run.data.metrics[k] == pytest.approx(v, rel=1e-12, abs=0) for k, v in numbers.items())
        assert run.data.metrics["wall_time_s"] == pytest.approx(recorded["wall_time_s"])
        assert run.data.tags["mlflow.source.git.commit"] == recorded["provenance"]["git_commit"] or not recorded["provenance"]["git_commit"]
        files = {f.path: f.file_size for f in client.list_artifacts(run.info.run_id)}
        assert files["recording.rrd"] == os.path.getsize(job / "recording.rrd")
        assert "timeseries.parquet" not in files  # only with --timeseries
        assert {f.path for f in client.list_artifacts(run.info.run_id, "hydra")} == {
            "hydra/config.yaml", "hydra/hydra.yaml", "hydra/overrides.yaml"}
    plotted = runs[jobs(sweep)[0].name]
    local = client.download_artifacts(plotted.info.run_id, "figure2.png", str(tmp_path / "down"))
    assert open(local, "rb").read() == (jobs(sweep)[0] / "figure2.png").read_bytes()
    assert not (tmp_path / "mlruns").exists() and (tmp_path / "store" / "mlartifacts").is_dir()


def test_exporting_again_adds_only_new_or_changed_runs(sweep, tmp_path, empty_db):
    MlflowClient = needs_mlflow()
    uri = new_store(empty_db, tmp_path / "store")
    unfinished = jobs(sweep)[1]
    (unfinished / "metrics.json").rename(tmp_path / "held.json")  # as while the job runs
    first = heli("export", "mlflow", sweep, "-t", uri)
    assert first.exit_code == 0 and "exported 2 MLflow run(s)" in first.output and "not finished" in first.output
    (tmp_path / "held.json").rename(unfinished / "metrics.json")  # the job finished since
    again = heli("export", "mlflow", sweep, "-t", uri)
    assert again.exit_code == 0, again.output
    assert "exported 1 MLflow run(s)" in again.output and "1 already there" in again.output
    runs = runs_of(MlflowClient(tracking_uri=uri), "heli")
    assert sorted(runs) == sorted([j.name for j in jobs(sweep)] + ["/".join(sweep.parts[-2:])])
    parent_ids = {r.data.tags.get("mlflow.parentRunId") for r in runs.values() if "heli.job" in r.data.tags}
    assert len(parent_ids) == 1  # the late job joined the same parent run


def test_a_folder_store_and_the_time_series(sweep, tmp_path):
    MlflowClient = needs_mlflow()
    store = tmp_path / "mlruns_here"
    job = jobs(sweep)[0]
    before = os.environ.get("MLFLOW_ALLOW_FILE_STORE")
    result = heli("export", "mlflow", job, "--tracking-uri", f"file:{store}", "--timeseries", "--no-recording")
    assert result.exit_code == 0, result.output
    assert os.environ.get("MLFLOW_ALLOW_FILE_STORE") == before  # the opt-in does not outlive the call
    client = MlflowClient(tracking_uri=store.as_uri())
    run = runs_of(client, "heli")[job.name]
    files = {f.path: f.file_size for f in client.list_artifacts(run.info.run_id)}
    assert files["timeseries.parquet"] == os.path.getsize(job / "timeseries.parquet")
    assert "recording.rrd" not in files


@pytest.mark.parametrize("uri", ["http://10.0.0.5:5000", "https://example.org", "http://127.0.0.1.example.org:5000",
                                 "http://user:secret@127.0.0.1:5000", "http://127.0.0.1:5000/?next=1",
                                 "http://127.0.0.1:99999", "databricks", "postgresql://u@h/db",
                                 "sqlite:///:memory:", "sqlite://host/x.db", "file://otherhost/x", ""])
def test_anything_but_a_local_store_or_server_is_refused_before_mlflow_is_touched(tmp_path, uri, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, "mlflow", None)  # would fail loudly if imported
    (tmp_path / "runs").mkdir()
    result = heli("export", "mlflow", tmp_path / "runs", "--tracking-uri", uri)
    assert result.exit_code == 2, result.output
    assert result.output.startswith("heli: error: --tracking-uri:") and result.output.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]


def test_without_mlflow_one_line_names_the_extra(sweep, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "mlflow", None)
    monkeypatch.setitem(sys.modules, "mlflow.tracking", None)
    result = heli("export", "mlflow", sweep, "--tracking-uri", f"sqlite:///{tmp_path / 'm.db'}")
    assert result.exit_code == 2
    assert result.output.count("\n") == 1 and "pip install 'heli[mlflow]'" in result.output
    assert not (tmp_path / "m.db").exists()


def test_single_runs_in_a_folder_of_runs_have_no_parent(sweep, tmp_path, empty_db):
    MlflowClient = needs_mlflow()
    runs_dir = tmp_path / "outputs" / "runs"
    for i, job in enumerate(jobs(sweep)):
        shutil.copytree(job, runs_dir / f"2026-01-01/10-00-0{i}")  # as heli run writes single runs
    uri = new_store(empty_db, tmp_path / "store")
    result = heli("export", "mlflow", tmp_path / "outputs", "-t", uri)
    assert result.exit_code == 0, result.output
    runs = runs_of(MlflowClient(tracking_uri=uri), "heli")
    assert sorted(runs) == ["case=1 sim.T=0.05 disturbance.scale=0.5", "case=2 sim.T=0.05 disturbance.scale=0.5"]
    for run in runs.values():
        assert "mlflow.parentRunId" not in run.data.tags and "heli.sweep" not in run.data.tags
        folder = Path(run.data.tags["heli.path"])
        config = flat_leaves(yaml.safe_load((folder / ".hydra" / "config.yaml").read_text()))
        assert run.data.params == {**config, **expected_params(folder)}


def test_the_recorded_curves_read_back_as_metric_histories(sweep, tmp_path, empty_db):
    import pandas as pd

    MlflowClient = needs_mlflow()
    uri = new_store(empty_db, tmp_path / "store")
    job = jobs(sweep)[0]
    result = heli("export", "mlflow", job, "--tracking-uri", uri, "--experiment", "curves", "--no-recording")
    assert result.exit_code == 0, result.output
    client = MlflowClient(tracking_uri=uri)
    run = runs_of(client, "curves")[job.name]  # beside its sweep's parent run
    series = pd.read_parquet(job / "timeseries.parquet")
    assert len(series) <= 500  # a short run: every sample is a step
    for signal in ("x1_1", "u_2", "W_norm"):
        history = sorted(client.get_metric_history(run.info.run_id, f"ts/{signal}"), key=lambda m: m.step)
        assert [m.step for m in history] == list(range(len(series)))
        assert [m.value for m in history] == series[signal].tolist()
    assert run.data.params["sim.T"] == "0.05" and run.data.params["case"] in ("1", "2")
    bare = heli("export", "mlflow", jobs(sweep)[1], "--tracking-uri", uri, "--experiment", "flat", "--no-curves")
    assert bare.exit_code == 0, bare.output
    flat = runs_of(client, "flat")[jobs(sweep)[1].name]
    assert not any(name.startswith("ts/") for name in flat.data.metrics)
