"""heli diff (two real short runs; a run against a sweep), heli table --sort, column sets and units."""

from __future__ import annotations

import io
import json
import math

import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.tables.columns import header, unit_of

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)

SHORT = ("rerun.enabled=false", "output.summary=false", "output.timeseries=false")


def heli(*args: str):
    return CliRunner().invoke(app, list(args))


def md_rows(text: str, first: str) -> list[list[str]]:
    """The cells of the Markdown table whose header starts with ``| first``, header included, separator dropped."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {first}"))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip("|").split("|")])
    return [rows[0], *rows[2:]]


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("diff")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(root)
        for horizon in ("0.1", "0.3"):
            result = heli("run", f"sim.T={horizon}", *SHORT, f"hydra.run.dir=T{horizon}")
            assert result.exit_code == 0, result.output
    return root / "T0.1", root / "T0.3"


def test_diff_of_two_real_runs_config_then_metric_deltas(two_runs):
    a, b = two_runs
    result = heli("diff", str(a), str(b), "--precision", "6")
    assert result.exit_code == 0, result.output
    config = md_rows(result.stdout, "key")
    assert config == [["key", "A", "B"], ["sim.T", "0.1", "0.3"]]  # nothing else differs
    metrics = {row[0]: row[1:] for row in md_rows(result.stdout, "metric")[1:]}
    ma, mb = (json.loads((d / "metrics.json").read_text())["metrics"] for d in two_runs)
    assert metrics["t_end"] == ["s", "0.100000", "0.300000", "0.200000", "2.000000"]  # t_end is the horizon
    unit, va, vb, delta, rel = metrics["rmse_z1_1"]
    assert unit == "rad" and float(va) == pytest.approx(ma["rmse_z1_1"], abs=1e-6)
    assert float(delta) == pytest.approx(mb["rmse_z1_1"] - ma["rmse_z1_1"], abs=2e-6)
    assert float(rel) == pytest.approx((mb["rmse_z1_1"] - ma["rmse_z1_1"]) / ma["rmse_z1_1"], abs=2e-6)
    assert metrics["violations_1"][0] == ""  # dimensionless: no unit
    same = heli("diff", str(a), str(a), "-m", "rmse_*")
    assert "config: the same" in same.stdout
    assert [r[0] for r in md_rows(same.stdout, "metric")[1:]] == ["rmse_z1_1", "rmse_z1_2"]
    assert {r[4] for r in md_rows(same.stdout, "metric")[1:]} == {"0.0000"}


def make_job(folder, overrides, rmse, status="ok", t=40.0):
    (folder / ".hydra").mkdir(parents=True)
    (folder / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    (folder / ".hydra" / "hydra.yaml").write_text(yaml.safe_dump({"hydra": {"runtime": {"choices": {"case": "1"}}}}))
    (folder / ".hydra" / "config.yaml").write_text(yaml.safe_dump({"sim": {"T": t}, "controller": {"c1": [10, 15]}}))
    metrics = {} if rmse is None else {"t_end": t, "rmse_z1_1": rmse, "rmse_z1_2": 2 * rmse, "iae_z1_1": rmse}
    payload = {"status": status, "error": None, "message": "", "overrides": overrides, "metrics": metrics,
               "provenance": {"config_hash": "h", "git_commit": "abc", "numpy": "2"}, "wall_time_s": 1.0}
    (folder / "metrics.json").write_text(json.dumps(payload))


@pytest.fixture
def sweep(tmp_path, monkeypatch):
    """A sweep of four jobs over sim.T with rmse 0.3, 0.1, missing (error), 0.2."""
    sw = tmp_path / "sw"
    sw.mkdir()
    (sw / "multirun.yaml").write_text(yaml.safe_dump({"hydra": {"overrides": {"task": ["sim.T=1,2,3,4"]}}}))
    for num, rmse in enumerate((0.3, 0.1, None, 0.2)):
        make_job(sw / f"{num}_sim.T={num + 1}", [f"sim.T={num + 1}"], rmse, "error" if rmse is None else "ok", t=num + 1.0)
    make_job(tmp_path / "run", [], 0.25)
    monkeypatch.chdir(tmp_path)
    return sw


def test_diff_a_run_against_each_job_of_a_sweep(sweep):
    result = heli("diff", "run", "sw", "-m", "rmse_z1_1")
    assert result.exit_code == 0, result.output
    blocks = result.stdout.split("\n\nA: ")
    assert len(blocks) == 4 and "B: sw/1_sim.T=2  (ok)" in blocks[1]
    deltas = [md_rows(block, "metric")[1] for block in blocks]
    assert [d[4] for d in deltas] == ["0.0500", "-0.1500", "--", "-0.0500"]  # B - A against 0.25
    assert md_rows(blocks[1], "key")[1] == ["sim.T", "40.0", "2.0"]


def test_diff_bad_paths_are_one_line_exit_2(sweep):
    for args, word in ((["nowhere", "run"], "A: no such folder"), (["run", "."], "B: not a run or sweep folder"),
                       (["sw", "sw"], "B: compare a run with a sweep"), (["run", "run", "-m", "zzz"], "--metrics")):
        result = heli("diff", *args)
        assert result.exit_code == 2, args
        assert result.stderr.startswith(f"heli: error: {word}") and result.stderr.count("\n") == 1


def csv_of(*args: str) -> pd.DataFrame:
    result = heli("table", "sw", "-f", "csv", *args)
    assert result.exit_code == 0, result.output
    return pd.read_csv(io.StringIO(result.stdout))


def test_sort_ascending_and_descending_missing_last(sweep):
    up = csv_of("--sort", "rmse_z1_1", "-c", "job,rmse_z1_1")
    assert up["job"].tolist() == [1, 3, 0, 2] and math.isnan(up["rmse_z1_1"].iloc[-1])
    down = csv_of("--sort", "rmse_z1_1", "--desc", "-c", "job,rmse_z1_1")
    assert down["job"].tolist() == [0, 3, 1, 2]
    by_status = csv_of("--sort", "status,rmse_z1_1", "-c", "job")  # text, then the number within
    assert by_status["job"].tolist() == [2, 1, 3, 0]
    grouped = csv_of("-g", "status", "--agg", "mean", "-c", "rmse_z1_1", "--sort", "n", "--desc")
    assert grouped["status"].tolist() == ["ok", "error"]
    for args, word in ((["--sort", "zzz"], "--sort"), (["--desc"], "--desc: needs --sort")):
        result = heli("table", "sw", *args)
        assert result.exit_code == 2 and result.stderr.startswith(f"heli: error: {word}"), args


def test_a_label_filter_on_unlabelled_runs_finds_none(sweep):
    assert csv_of("--where", "tags=paper", "-c", "job,status").empty
    assert csv_of("--where", "name!=x", "-c", "job")["job"].tolist() == [0, 1, 2, 3]
    assert heli("table", "sw", "--where", "nope=1").exit_code == 2  # any other unknown column stays an error


def test_column_sets_default_for_people_all_for_data(sweep):
    md = heli("table", "sw").stdout
    head = md_rows(md, "  job")[0]
    assert head == ["job", "sim.T", "status", "rmse_z1_1 [rad]", "rmse_z1_2 [rad]"]  # one sweep: no path column
    tex = heli("table", "sw", "-f", "latex").stdout
    assert r"rmse\_z1\_1 [rad]" in tex and "config" not in tex and "git" not in tex
    full = csv_of()  # data formats keep every column, bare names
    assert {"config_hash", "git_commit", "path", "wall_time_s", "iae_z1_1", "error"} <= set(full.columns)
    assert "rmse_z1_1" in full.columns and not any("[" in c for c in full.columns)
    assert list(csv_of("-c", "default").columns) == ["job", "sim.T", "status", "rmse_z1_1", "rmse_z1_2"]
    everything = md_rows(heli("table", "sw", "-c", "all").stdout, "sweep")[0]
    assert "config_hash" in everything and "iae_z1_1 [rad s]" in everything and "wall_time_s [s]" in everything
    grouped = md_rows(heli("table", "sw", "-g", "status", "--agg", "mean").stdout, "status")[0]
    assert grouped == ["status", "n", "n_failed", "rmse_z1_1_mean [rad]", "rmse_z1_2_mean [rad]"]


def test_units_of_metric_columns():
    assert header("max_abs_u0_2") == "max_abs_u0_2 [V]" and header("time_outside_1_std") == "time_outside_1_std [s]"
    assert header("rmse_z1_1_count") == "rmse_z1_1_count" and header("case") == "case"
    assert unit_of("violations_1") == "-" and header("violations_1") == "violations_1"
    assert unit_of("settling_time_2") == "s" and unit_of("itae_z1_1") == "rad s^2" and unit_of("sim.T") is None
