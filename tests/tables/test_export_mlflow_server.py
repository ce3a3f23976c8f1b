"""``heli export mlflow --tracking-uri http://127.0.0.1:PORT``: a real ``mlflow server`` on loopback, read back with
MLflow's own client; an export killed midway is completed by the next one, with no run twice.

The server is MLflow's full package (``pip install -e '.[mlflow-server]'``, which CI installs), or any ``mlflow``
executable with its server named by ``HELI_TEST_MLFLOW_SERVER`` (a server kept in an environment of its own).
Without either the tests are skipped, saying so. The values are checked against the run folders read
independently (``tests/tables/test_export_mlflow.py``'s readers), not against heli's exporter.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from heli_cli.cli.app import app
from tests.tables.test_export_mlflow import expected_params, flat_leaves

#: a server's start takes seconds (a minute on a loaded machine); the module's fixtures are made once: all its
#: tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group(__name__)]

SERVER_ENV = "HELI_TEST_MLFLOW_SERVER"
#: Seconds the server may take to answer /health (its database migrations, its imports on a loaded machine).
START_S = 240.0
NOTES = "the sweep of the server test"


def server_command() -> list[str]:
    given = os.environ.get(SERVER_ENV)
    if given:
        return [given]
    if importlib.util.find_spec("flask") is None or importlib.util.find_spec("mlflow") is None:
        pytest.skip(f"no MLflow server installed: pip install -e '.[mlflow-server]' (or {SERVER_ENV}=PATH/TO/mlflow)")
    return [sys.executable, "-m", "mlflow"]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def healthy(uri: str) -> bool:
    try:
        with urllib.request.urlopen(f"{uri}/health", timeout=2) as reply:
            return reply.status == 200
    except OSError:
        return False


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    """``mlflow server`` on 127.0.0.1 with a SQLite store and proxied artifacts; its process group killed at the end."""
    command = server_command()
    folder = tmp_path_factory.mktemp("mlflow_server")
    port = free_port()
    uri = f"http://127.0.0.1:{port}"
    env = {**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true", "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}
    log = open(folder / "server.log", "wb")
    proc = subprocess.Popen([*command, "server", "--host", "127.0.0.1", "--port", str(port), "--workers", "1",
                             "--backend-store-uri", f"sqlite:///{folder / 'mlflow.db'}",
                             "--artifacts-destination", str(folder / "artifacts")],
                            cwd=folder, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + START_S
        while not healthy(uri):
            if proc.poll() is not None or time.monotonic() > deadline:
                tail = (folder / "server.log").read_text(errors="replace")[-2000:]
                pytest.fail(f"mlflow server did not answer on {uri} within {START_S:.0f} s:\n{tail}")
            time.sleep(0.2)
        yield uri
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(15)
        log.close()


@pytest.fixture(scope="module")
def labelled_sweep(tmp_path_factory):
    """Two jobs (case 1, 2) with a name, tags and notes, and a figure in the first."""
    base = tmp_path_factory.mktemp("server_sweep")
    with contextlib.chdir(base):
        made = CliRunner().invoke(app, ["run", "-m", "case=1,2", "sim.T=0.2", "tags=[lab,server]", f"notes={NOTES}",
                                        f"hydra.sweep.dir={base / 'sw'}"])
        assert made.exit_code == 0, made.output
        first = sorted((base / "sw").glob("0_*"))[0]
        plotted = CliRunner().invoke(app, ["plot", str(first), "--format", "png"])
        assert plotted.exit_code == 0, plotted.output
    return base / "sw"


def client_of(uri):
    from mlflow.tracking import MlflowClient

    os.environ["MLFLOW_DISABLE_TELEMETRY"] = "true"
    return MlflowClient(tracking_uri=uri)


def runs_of(client, experiment):
    found = client.get_experiment_by_name(experiment)
    return client.search_runs([found.experiment_id]) if found is not None else []


def jobs(sweep):
    return sorted(p for p in sweep.iterdir() if p.is_dir() and not p.name.startswith("."))


def test_a_sweep_exported_to_a_real_server_reads_back_with_its_curves(server, labelled_sweep, tmp_path):
    pytest.importorskip("mlflow")
    done = CliRunner().invoke(app, ["export", "mlflow", str(labelled_sweep), "--tracking-uri", server, "-e", "lab"])
    assert done.exit_code == 0, done.output
    assert re.fullmatch(rf"exported 3 MLflow run\(s\) into experiment 'lab' \(id \d+\) of {server}\n", done.output)
    client = client_of(server)
    runs = {r.info.run_name: r for r in runs_of(client, "lab")}
    parent = runs.pop("/".join(labelled_sweep.parts[-2:]))
    assert parent.data.tags["heli.kind"] == "sweep" and parent.data.metrics == {"n_jobs": 2.0, "n_failed": 0.0}
    assert {f.path for f in client.list_artifacts(parent.info.run_id)} >= {"metrics.csv", "multirun.yaml"}
    assert sorted(runs) == [j.name for j in jobs(labelled_sweep)]
    for job in jobs(labelled_sweep):
        run = runs[job.name]
        recorded = json.loads((job / "metrics.json").read_text())
        config = flat_leaves(yaml.safe_load((job / ".hydra" / "config.yaml").read_text()))
        given = {**expected_params(job), "notes": NOTES}  # overrides.yaml escapes the spaces of the notes
        assert run.data.params == {**config, **given}  # every resolved key, the overrides as given
        numbers = {k: v for k, v in recorded["metrics"].items()
                   if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)}
        assert numbers and all(run.data.metrics[k] == v for k, v in numbers.items())
        assert run.data.tags["heli.tags"] == "lab,server" and run.data.tags["mlflow.note.content"] == NOTES
        assert run.data.tags["mlflow.parentRunId"] == parent.info.run_id
        assert run.data.tags["heli.status"] == recorded["status"] and run.info.status == "FINISHED"
        assert run.data.tags["heli.host"] == socket.gethostname() and run.data.tags["heli.path"] == str(job.resolve())
        series = pd.read_parquet(job / "timeseries.parquet")
        assert 1 < len(series) <= 500
        for signal_name in ("x1_1", "x1_2", "u_1", "W_norm"):
            history = sorted(client.get_metric_history(run.info.run_id, f"ts/{signal_name}"), key=lambda m: m.step)
            assert [m.step for m in history] == list(range(len(series)))
            assert [m.value for m in history] == series[signal_name].tolist()
        files = {f.path: f.file_size for f in client.list_artifacts(run.info.run_id)}
        assert files["metrics.json"] == os.path.getsize(job / "metrics.json")
        assert files["recording.rrd"] == os.path.getsize(job / "recording.rrd")
        assert {f.path for f in client.list_artifacts(run.info.run_id, "hydra")} == {
            "hydra/config.yaml", "hydra/hydra.yaml", "hydra/overrides.yaml"}
    first = runs[jobs(labelled_sweep)[0].name]
    local = client.download_artifacts(first.info.run_id, "figure2.png", str(tmp_path / "down"))
    assert Path(local).read_bytes() == (jobs(labelled_sweep)[0] / "figure2.png").read_bytes()
    again = CliRunner().invoke(app, ["export", "mlflow", str(labelled_sweep), "--tracking-uri", server, "-e", "lab"])
    assert again.exit_code == 0 and "exported 0 MLflow run(s)" in again.output and "2 already there" in again.output
    assert len(runs_of(client, "lab")) == 3


#: heli's command line, with MlflowClient.log_artifact patched to SIGKILL this process at the second artifact of
#: the job folder ``sys.argv[1]``: its run is made, its params, metrics and curves logged, one file uploaded.
KILLED_MIDWAY = """
import os, signal, sys
from mlflow.tracking import MlflowClient
from heli_cli.cli.app import main

folder, seen, original = sys.argv[1] + os.sep, [0], MlflowClient.log_artifact
def log_artifact(self, run_id, local_path, *args, **kwargs):
    if str(local_path).startswith(folder):
        seen[0] += 1
        if seen[0] == 2:
            os.kill(os.getpid(), signal.SIGKILL)
    return original(self, run_id, local_path, *args, **kwargs)
MlflowClient.log_artifact = log_artifact
sys.argv = ["heli", *sys.argv[2:]]
main()
"""


def test_an_export_killed_midway_is_completed_by_the_next_without_a_run_twice(server, labelled_sweep, tmp_path):
    from mlflow.entities import ViewType

    sweep = tmp_path / "sw"
    shutil.copytree(labelled_sweep, sweep)
    args = ["export", "mlflow", str(sweep), "--tracking-uri", server, "-e", "killed"]
    killed = subprocess.run([sys.executable, "-c", KILLED_MIDWAY, str(jobs(sweep)[0].resolve()), *args],
                            capture_output=True, text=True, timeout=300)
    assert killed.returncode == -signal.SIGKILL, killed.stderr
    client = client_of(server)
    experiment = client.get_experiment_by_name("killed").experiment_id
    left = runs_of(client, "killed")
    assert [r.info.status for r in left if "heli.job" in r.data.tags] == ["RUNNING"]  # the job it was exporting
    assert not any("heli.record" in r.data.tags for r in left if "heli.job" in r.data.tags)
    done = CliRunner().invoke(app, args)
    assert done.exit_code == 0, done.output
    assert "exported 2 MLflow run(s)" in done.output  # both jobs; the parent was complete already
    runs = runs_of(client, "killed")
    paths = [r.data.tags["heli.path"] for r in runs]
    assert sorted(paths) == sorted([str(sweep.resolve()), *(str(j.resolve()) for j in jobs(sweep))])  # each once
    assert all("heli.record" in r.data.tags and r.info.status == "FINISHED" for r in runs)
    parent = next(r for r in runs if r.data.tags.get("heli.kind") == "sweep")
    assert {r.data.tags.get("mlflow.parentRunId") for r in runs if "heli.job" in r.data.tags} == {parent.info.run_id}
    deleted = client.search_runs([experiment], run_view_type=ViewType.DELETED_ONLY)
    assert [r.info.run_id for r in deleted] == [r.info.run_id for r in left if "heli.job" in r.data.tags]
    for run in runs:
        if "heli.job" in run.data.tags:
            history = client.get_metric_history(run.info.run_id, "ts/x1_1")
            assert len(history) == len(pd.read_parquet(Path(run.data.tags["heli.path"]) / "timeseries.parquet"))
