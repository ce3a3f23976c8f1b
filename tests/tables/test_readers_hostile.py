"""Hostile job folders and output paths: every reader and writer of tables, listings and plots.

Regression tests for issue 11: defect 4 (``--out`` replaced symlinks and special
files), defect 9 (a malformed metrics.json crashed every reader), defect 16
(a deleted or never-started job dropped out of the table; "1 5" status counts;
``--group-by`` counted failed rows in ``n``; 1e30 printed as 31 digits) and
"every job of a sweep is in the table". Job folders are made by hand, as heli
writes them; one test runs a real two-job sweep.
"""

from __future__ import annotations

import json
import math
import os
import threading
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.errors import KeyedError
from heli_cli.sim.trajectory import AXIS_SIGNALS, SCALAR_SIGNALS
from heli_cli.sinks.files import atomic_path, output_target, write_text
from heli_cli.sinks.run_folder import read_payload
from heli_cli.tables import export
from heli_cli.tables.collect import FAILED, collect
from heli_cli.tables.expected import HELI_SUBDIR, sweep_jobs
from heli_cli.tables.query import group
from heli_cli.tables.sweep_table import write_sweep_table
from test_table import m, make_job

BASIC = "hydra._internal.core_plugins.basic_sweeper.BasicSweeper"
#: (file content, words of the reason): each broke a reader before (a traceback, or a wrong row).
MALFORMED = [
    ("[1,2,3]", "not a JSON object (got a list)"),
    ("NaN", "not a JSON object (got a number)"),
    ('{"status":5,"metrics":"x"}', "status is a number"),
    ('{"status":"ok","metrics":"x"}', "metrics is text, not an object"),
    ("", "empty"),
    ('{"status": "ok", "metrics": {"rmse_z1_1": 0.1', "not valid JSON"),
    ('{"status":"ok","metrics":{"rmse_z1_1":[1,2]}}', "metrics.rmse_z1_1 is a list"),
    ('{"status":"ok","overrides":"case=1"}', "overrides is not a list of text"),
    ('{"status":"ok","provenance":[1]}', "provenance is a list"),
    ('{"status":"ok","provenance":{"seeds":3}}', "provenance.seeds is a number"),
    ('{"status":"ok","wall_time_s":"fast"}', "wall_time_s is text"),
    ('{"status":"5 ok"}', "not a status word"),
    ("[" * 100_000, "not valid JSON"),
    (b"\xff\xfe\x00garbage", "not valid JSON"),
]


def heli(*args: str):
    return CliRunner().invoke(app, list(args))


def one_error_line(result, word: str) -> None:
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith(f"heli: error: {word}"), result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.output


def write_multirun(sweep: Path, task: list[str], sweeper: str = BASIC, subdir: str = HELI_SUBDIR) -> None:
    """The parts of the multirun.yaml Hydra's sweeper writes that heli reads back."""
    sweep.mkdir(parents=True, exist_ok=True)
    hydra = {"sweep": {"dir": str(sweep), "subdir": subdir}, "sweeper": {"_target_": sweeper, "max_batch_size": None, "params": None},
             "overrides": {"hydra": [f"hydra.sweep.dir={sweep}", "hydra.mode=MULTIRUN"], "task": task},
             "job": {"config": {"override_dirname": {"kv_sep": "=", "item_sep": ",", "exclude_keys": []}}}}
    (sweep / "multirun.yaml").write_text(yaml.safe_dump({"hydra": hydra}))


def three_case_sweep(tmp_path: Path) -> Path:
    """A sweep over case=1,2,3 (sim.T=5 for all) where only job 0 exists (jobs 1, 2 never started)."""
    sweep = tmp_path / "sw"
    write_multirun(sweep, ['case="1","2","3"', "sim.T=5"])
    make_job(sweep / "0_case=1,sim.T=5", ['case="1"', "sim.T=5"], m(0.1, 0.2), choices={"case": "1"})
    return sweep


def timeseries(n: int = 5) -> pd.DataFrame:
    t = np.linspace(0.0, 0.1, n)
    columns = {"t": t}
    for name in AXIS_SIGNALS:
        columns[f"{name}_1"], columns[f"{name}_2"] = np.sin(t), np.cos(t)
    columns.update({name: t for name in SCALAR_SIGNALS})
    return pd.DataFrame(columns)


# --- defect 4: output paths -------------------------------------------------------------------

@pytest.fixture
def table_dir(tmp_path, monkeypatch):
    sweep = tmp_path / "sw"
    write_multirun(sweep, ['case="1"'])
    make_job(sweep / "0_case=1", ['case="1"'], m(0.1, 0.2))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_out_through_a_symlink_writes_the_target_and_keeps_the_link(table_dir):
    (table_dir / "real.csv").write_text("old\n")
    (table_dir / "link.csv").symlink_to("real.csv")
    (table_dir / "dangling.csv").symlink_to("sub/new.csv")
    (table_dir / "sub").mkdir()
    for name in ("link.csv", "dangling.csv"):
        result = heli("table", "sw", "-c", "case,rmse_z1_1", "--out", name)
        assert result.exit_code == 0, result.output
        assert (table_dir / name).is_symlink()
    assert (table_dir / "real.csv").read_text().splitlines() == ["case,rmse_z1_1", "1,0.1"]
    assert (table_dir / "sub" / "new.csv").read_text() == (table_dir / "real.csv").read_text()
    assert not [p for p in table_dir.rglob(".*.tmp")], "temporary file left behind"


@pytest.mark.parametrize("kind", ["folder", "fifo", "symlink to /dev/null", "symlink to a folder", "under a file", "symlink loop"])
def test_out_refuses_what_is_not_a_regular_file_and_changes_nothing(table_dir, kind):
    target = table_dir / "t.csv"
    if kind == "folder":
        target.mkdir()
    elif kind == "fifo":
        os.mkfifo(target)
    elif kind == "symlink to /dev/null":
        target.symlink_to(os.devnull)
    elif kind == "symlink to a folder":
        (table_dir / "d").mkdir()
        target.symlink_to("d")
    elif kind == "under a file":
        (table_dir / "plain").write_text("keep\n")
        target = table_dir / "plain" / "t.csv"
    else:
        target.symlink_to("t.csv")
    before = sorted((str(p), p.is_symlink(), p.is_dir()) for p in table_dir.rglob("*"))
    one_error_line(heli("table", "sw", "--out", str(target)), "--out:")
    assert sorted((str(p), p.is_symlink(), p.is_dir()) for p in table_dir.rglob("*")) == before
    if kind == "fifo":
        assert target.is_fifo()
    if kind == "under a file":
        assert (table_dir / "plain").read_text() == "keep\n"


def test_out_into_a_new_folder_creates_it(table_dir):
    result = heli("table", "sw", "--out", "new/deeper/t.md")
    assert result.exit_code == 0, result.output
    assert (table_dir / "new" / "deeper" / "t.md").read_text().startswith("|   job |")  # one sweep: no sweep column


def test_output_target_and_atomic_path(tmp_path):
    real = tmp_path / "real.txt"
    real.write_text("old")
    link = tmp_path / "link.txt"
    link.symlink_to(real)
    assert output_target(link) == real.resolve() and output_target(tmp_path / "new.txt") == (tmp_path / "new.txt").resolve()
    write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    with pytest.raises(KeyedError, match="^study: .* is a folder"):
        output_target(tmp_path, "study")
    with pytest.raises(KeyedError, match="character device"):
        with atomic_path(os.devnull):
            pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.txt", "real.txt"]


def test_plot_out_refuses_a_folder_and_skips_a_truncated_parquet(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    sweep = tmp_path / "sw"
    write_multirun(sweep, ['case="1","2"'])
    for num in (0, 1):
        job = make_job(sweep / f"{num}_case={num + 1}", [f'case="{num + 1}"'], m(0.1, 0.2))
        timeseries().to_parquet(job / "timeseries.parquet")
    (tmp_path / "fig.png").mkdir()
    one_error_line(heli("plot", "sw", "--out", "fig", "--format", "png"), "--out:")
    damaged = sweep / "1_case=2" / "timeseries.parquet"
    damaged.write_bytes(damaged.read_bytes()[:100])
    (sweep / "0_case=1" / "metrics.json").write_text("[1,2,3]")
    result = heli("plot", "sw", "--format", "png")
    assert result.exit_code == 0, result.output
    assert "1_case=2: timeseries.parquet unreadable, skipped" in result.stderr
    assert (sweep / "figure2.png").stat().st_size > 10_000
    (sweep / "0_case=1" / "timeseries.parquet").write_bytes(b"")
    one_error_line(heli("plot", "sw", "--format", "png"), "sw: no readable timeseries.parquet")


# --- defect 9: malformed metrics.json ----------------------------------------------------------

@pytest.mark.parametrize("content,reason", MALFORMED, ids=[r for _, r in MALFORMED])
def test_read_payload_calls_a_malformed_file_corrupt(tmp_path, content, reason):
    path = tmp_path / "metrics.json"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    payload = read_payload(path)
    assert payload["status"] == "corrupt" and payload["error"].startswith("metrics.json: ")
    assert reason in payload["error"]


def test_read_payload_missing_folder_and_fifo_without_blocking(tmp_path):
    assert read_payload(tmp_path / "metrics.json")["status"] == "missing"
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "metrics.json").mkdir()
    assert read_payload(tmp_path / "d" / "metrics.json") == {"status": "corrupt", "error": "metrics.json: not a regular file (a folder)"}
    os.mkfifo(tmp_path / "fifo.json")
    got = {}
    reader = threading.Thread(target=lambda: got.update(read_payload(tmp_path / "fifo.json")), daemon=True)
    reader.start()
    reader.join(timeout=10)
    assert got.get("status") == "corrupt", "read_payload blocked on a FIFO"
    good = {"status": "ok", "metrics": {"rmse_z1_1": None, "worst_by": "rmse_z1"}, "overrides": ["case=1"]}
    (tmp_path / "metrics.json").write_text(json.dumps(good))
    back = read_payload(tmp_path / "metrics.json")
    assert back["status"] == "ok" and math.isnan(back["metrics"]["rmse_z1_1"]) and back["metrics"]["worst_by"] == "rmse_z1"


@pytest.mark.parametrize("content,reason", MALFORMED[:6], ids=[r for _, r in MALFORMED[:6]])
def test_every_reader_survives_a_malformed_job(tmp_path, monkeypatch, content, reason):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "outputs" / "sweeps" / "2026-01-01" / "10-00-00-000000"
    write_multirun(out, ['case="1","2"'])
    make_job(out / "0_case=1", ['case="1"'], m(0.1, 0.2))
    bad = make_job(out / "1_case=2", ['case="2"'], m(0.3, 0.4))
    (bad / "metrics.json").write_text(content)
    table = write_sweep_table(out)  # what heli run -m writes when the sweep ends
    assert table["status"].tolist() == ["ok", "corrupt"] and reason in table.loc[1, "error"]
    assert table.loc[1, "case"] == 2, "the overrides still come from .hydra/overrides.yaml"
    assert pd.read_csv(out / "metrics.csv")["status"].tolist() == ["ok", "corrupt"]
    result = heli("table", "outputs", "-c", "job,status,error", "-f", "csv")
    assert result.exit_code == 0, result.output
    assert "corrupt" in result.stdout.splitlines()[2]
    result = heli("runs", "--plain")
    assert result.exit_code == 0, result.output
    assert "1 ok, 1 corrupt" in result.stdout
    assert "corrupt" in FAILED  # heli plot with a corrupt metrics.json: test_plot_out_refuses_a_folder_and_skips...


def test_a_damaged_hydra_snapshot_costs_only_its_values(tmp_path):
    sweep = three_case_sweep(tmp_path)
    make_job(sweep / "1_case=2,sim.T=5", ['case="2"', "sim.T=5"], m(0.3, 0.4), choices={"case": "2"})
    snapshot = sweep / "1_case=2,sim.T=5" / ".hydra"
    (snapshot / "overrides.yaml").write_text("[: not yaml")
    (snapshot / "hydra.yaml").write_text("- a list\n- not a mapping\n")
    (snapshot / "config.yaml").write_bytes(b"\xff\xfe\x00")
    (sweep / "1_case=2,sim.T=5" / "metrics.json").write_text('{"status": "ok", "metrics": {"rmse_z1_1": 0.3}}')
    table = collect([sweep])
    assert table["status"].tolist() == ["ok", "ok", "missing"] and table["rmse_z1_1"].tolist()[:2] == [0.1, 0.3]
    assert table.loc[1, "case"] is pd.NA or pd.isna(table.loc[1, "case"]), "no override recorded, none invented"


def test_heli_runs_lists_a_corrupt_single_run_and_counts_words(tmp_path):
    make_job(tmp_path / "runs" / "2026-01-01" / "10-00-00-000001", ["case=2"], m(0.1, 0.2))
    (tmp_path / "runs" / "2026-01-01" / "10-00-00-000001" / "metrics.json").write_text('{"status":5,"metrics":"x"}')
    odd = make_job(tmp_path / "runs" / "2026-01-01" / "10-00-00-000002", ["case=3"], m(0.1, 0.2))
    payload = json.loads((odd / "metrics.json").read_text())
    payload["metrics"]["rmse_z1_1"] = "n/a"  # text where a number belongs: shown, not formatted
    (odd / "metrics.json").write_text(json.dumps(payload))
    result = heli("runs", str(tmp_path), "--plain")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert "corrupt" in lines[2] and "case=2" in lines[2] and "n/a/0.2" in lines[1]


def test_finished_treats_a_corrupt_job_as_not_done(tmp_path, compose_cfg):
    from heli_cli.launch.job import config_hash, finished

    cfg = compose_cfg("sim.T=0.05")
    done = {"status": "ok", "metrics": {}, "provenance": {"config_hash": config_hash(cfg)}}
    (tmp_path / "metrics.json").write_text(json.dumps(done))
    assert finished(cfg, tmp_path)["status"] == "ok"
    for content, _ in MALFORMED:
        (tmp_path / "metrics.json").write_bytes(content if isinstance(content, bytes) else content.encode())
        assert finished(cfg, tmp_path) is None, content[:30]


# --- every job of a sweep is in the table ------------------------------------------------------

def test_jobs_that_never_started_are_missing_rows(tmp_path):
    sweep = three_case_sweep(tmp_path)
    table = collect([sweep])
    assert table["job"].tolist() == [0, 1, 2]
    assert table["status"].tolist() == ["ok", "missing", "missing"]
    assert table["case"].tolist() == [1, 2, 3] and table["sim.T"].tolist() == [5, 5, 5]
    assert [Path(p).name for p in table["path"]] == ["0_case=1,sim.T=5", "1_case=2,sim.T=5", "2_case=3,sim.T=5"]
    assert "never started" in table.loc[1, "error"] and math.isnan(table.loc[1, "rmse_z1_1"])
    assert not (sweep / "1_case=2,sim.T=5").exists(), "a reader made a folder"


def test_a_deleted_job_folder_and_an_empty_one_stay_in_the_table(tmp_path, monkeypatch):
    sweep = three_case_sweep(tmp_path)
    make_job(sweep / "2_case=3,sim.T=5", ['case="3"', "sim.T=5"], m(0.5, 0.6), choices={"case": "3"})
    (sweep / "1_case=2,sim.T=5").mkdir()  # Hydra made the folder, the job never wrote anything
    table = collect([sweep])
    assert table["status"].tolist() == ["ok", "missing", "ok"] and table["case"].tolist() == [1, 2, 3]
    assert "did not finish" in table.loc[1, "error"]
    monkeypatch.chdir(tmp_path)
    result = heli("runs", ".", "--plain")
    assert result.exit_code == 0 and "2 ok, 1 missing" in result.stdout, result.output


def test_an_exotic_sweep_keeps_the_folders_found(tmp_path):
    sweep = three_case_sweep(tmp_path)
    write_multirun(sweep, ['case="1","2","3"', "sim.T=5"], sweeper="hydra_plugins.hydra_optuna_sweeper.OptunaSweeper")
    assert sweep_jobs(sweep) is None and len(collect([sweep])) == 1
    write_multirun(sweep, ['case="1","2","3"'], subdir="${hydra.job.num}")
    assert sweep_jobs(sweep) is None and len(collect([sweep])) == 1
    (sweep / "multirun.yaml").write_text("[: not yaml")
    table = collect([sweep])  # the folder found, and a corrupt row for the definition that cannot be read
    assert sweep_jobs(sweep) is None and table["status"].tolist() == ["corrupt", "ok"]
    assert table.loc[0, "error"].startswith("multirun.yaml: not valid YAML")


def test_a_sweep_with_no_job_folder_at_all_lists_every_job(tmp_path, monkeypatch):
    sweep = tmp_path / "sw"
    write_multirun(sweep, ["controller.rbf.seed=range(0,4)"])
    monkeypatch.chdir(tmp_path)
    result = heli("table", "sw", "-c", "job,controller.rbf.seed,status", "-f", "csv")
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[1:] == [f"{s},{s},missing" for s in range(4)]


def test_a_real_sweep_killed_and_damaged_resumes_to_every_job(tmp_path, monkeypatch):
    """Hydra's own folder names match the recomputed ones; a corrupt and a deleted job both re-run."""
    import shutil

    monkeypatch.chdir(tmp_path)
    args = ["-m", "case=1,2", "controller.c1=[1,2]", "sim.T=0.05", "rerun.enabled=false", "output.summary=false",
            "hydra.sweep.dir=sw"]
    assert heli("run", *args).exit_code == 0
    sweep = tmp_path / "sw"
    folders = sorted(p.name for p in sweep.iterdir() if p.is_dir() and not p.name.startswith("."))
    assert [j.name for j in sweep_jobs(sweep)] == folders and len(folders) == 2
    (sweep / folders[0] / "metrics.json").write_text("[1,2,3]")
    shutil.rmtree(sweep / folders[1])
    result = heli("table", "sw", "-c", "job,case,status", "-f", "csv")
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[1:] == ["0,1,corrupt", "1,2,missing"]
    result = heli("run", "--resume", "sw")
    assert result.exit_code == 0, result.output
    table = pd.read_parquet(sweep / "metrics.parquet")
    assert table["status"].tolist() == ["ok", "ok"] and [Path(p).name for p in table["path"]] == folders


# --- defect 16: counts, group-by n, large numbers ----------------------------------------------

def test_group_by_n_counts_results_only_and_ignores_failed_numbers(tmp_path):
    sweep = three_case_sweep(tmp_path)
    write_multirun(sweep, ['case="1","1","1","2"', "sim.T=5"])  # four jobs: three of case 1, one of case 2
    make_job(sweep / "1_case=1,sim.T=5", ['case="1"', "sim.T=5"], m(0.3, 0.4), choices={"case": "1"})
    make_job(sweep / "2_case=1,sim.T=5", ['case="1"', "sim.T=5"], m(9.0, 9.0), status="error", error="OSError: disk full",
             choices={"case": "1"})  # metrics of a run that failed after the simulation: not a result
    out = group(collect([sweep]), ["case"], ["mean", "count"], ["rmse_z1_1"])
    assert out["case"].tolist() == [1, 2]
    assert out["n"].tolist() == [2, 0] and out["n_failed"].tolist() == [1, 1]
    assert out.loc[0, "rmse_z1_1_mean"] == pytest.approx(0.2) and out.loc[0, "rmse_z1_1_count"] == 2
    assert math.isnan(out.loc[1, "rmse_z1_1_mean"])


def test_markdown_and_latex_print_huge_and_tiny_numbers_in_scientific_notation():
    table = pd.DataFrame({"v": [1e30, -2.5e6, 2e-7, 0.1234, 0.0, 999_999.0], "k": pd.array([1, 2, 3, 4, 5, 6], dtype="Int64")})
    md = [line.split("|")[1].strip() for line in export.to_markdown(table, precision=4).splitlines()[2:]]
    assert md == ["1.000e+30", "-2.500e+06", "2.000e-07", "0.1234", "0.0000", "999999.0000"]
    assert "1.0e+30" in export.to_markdown(table, precision=2)
    tex = export.to_latex(table, precision=3)
    assert "1.00e+30 & 1" in tex and "0.123 & 4" in tex and "2.00e-07 & 3" in tex
    assert max(len(cell) for cell in md) < 15
