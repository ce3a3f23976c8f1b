"""Run labels (name, tags, notes): config keys, metrics.json, tables, heli runs, folder names, the config hash."""

from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.config.identity import build_labels
from heli_cli.errors import ConfigError

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)

SHORT = ("sim.T=0.1", "rerun.enabled=false", "output.summary=false")


def heli(*args: str):
    return CliRunner().invoke(app, list(args))


def run_dirs(root: Path) -> list[Path]:
    return sorted(p.parent for p in root.glob("outputs/runs/*/*/metrics.json"))


@pytest.fixture(scope="module")
def labelled(tmp_path_factory):
    """Two real short runs: one named and tagged, one not."""
    root = tmp_path_factory.mktemp("labels")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(root)
        for args in (("name=baseline", "tags=[paper,case2]", "notes=first try"), ()):
            result = heli("run", "case=2", *SHORT, *args)
            assert result.exit_code == 0, result.output
    return root


def test_labels_reach_metrics_json_and_the_folder_name(labelled):
    named = [d for d in run_dirs(labelled) if d.name.endswith("-baseline")]
    plain = [d for d in run_dirs(labelled) if not d.name.endswith("-baseline")]
    assert len(named) == 1 and len(plain) == 1
    payload = json.loads((named[0] / "metrics.json").read_text())
    assert (payload["name"], payload["tags"], payload["notes"]) == ("baseline", ["paper", "case2"], "first try")
    other = json.loads((plain[0] / "metrics.json").read_text())
    assert (other["name"], other["tags"], other["notes"]) == (None, [], "")
    # the same experiment under another name: one config hash (labels are not part of it)
    assert payload["provenance"]["config_hash"] == other["provenance"]["config_hash"]


def test_labels_in_the_table_filtered_and_grouped(labelled, monkeypatch):
    monkeypatch.chdir(labelled)
    result = heli("table", "-f", "csv", "-c", "name,tags,notes", "--where", "tags=paper")
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines() == ["name,tags,notes", 'baseline,"paper,case2",first try']
    for where in ("tags=pap", "tags=paper,case2", "name=other"):  # membership of one tag, not a substring
        assert heli("table", "-f", "csv", "-c", "name", "--where", where).stdout.splitlines() == ["name"], where
    result = heli("table", "-f", "csv", "-c", "name,status", "--where", "tags!=case2")
    assert result.stdout.splitlines() == ["name,status", ",ok"]  # the unnamed run: no name, no tags
    result = heli("table", "-f", "csv", "--group-by", "name", "--agg", "count", "-c", "t_end")
    assert result.exit_code == 0, result.output
    grouped = pd.read_csv(pd.io.common.StringIO(result.stdout))
    assert sorted(grouped["name"].fillna("-")) == ["-", "baseline"] and grouped["n"].tolist() == [1, 1]
    assert heli("table", "-f", "csv", "--where", "tags<paper").exit_code == 2


def test_heli_runs_shows_name_and_tags(labelled, monkeypatch):
    monkeypatch.chdir(labelled)
    result = heli("runs")
    assert result.exit_code == 0, result.output
    header, *rows = result.stdout.splitlines()
    assert "name" in header.split() and len(rows) == 2
    (named,) = [r for r in rows if "baseline [paper,case2]" in r]
    assert "name=baseline" not in named  # shown once, in its own column
    assert str(datetime.now().year) in named  # the time parsed from <time>-<name>, not left blank


@pytest.mark.parametrize("args,key", [
    (["name=../up"], "name"), (["name=a b"], "name"), (["name=-x"], "name"), (["name=.hidden"], "name"),
    (["name=" + "x" * 65], "name"), (["tags=[ok,no/slash]"], "tags[1]"), (["tags=[a,a]"], "tags"),
])
def test_a_bad_label_is_refused_in_one_line_before_anything_is_written(in_tmp, args, key):
    result = heli("run", *SHORT, *args)
    assert result.exit_code == 2
    assert result.stderr.startswith(f"heli: error: {key}: must") and result.stderr.count("\n") == 1
    assert not (in_tmp / "outputs").exists()


def test_build_labels_rules():
    assert build_labels("run_1.2+b", ["x", "case-2"], "any text, here") .name == "run_1.2+b"
    assert build_labels(None, None, None).payload() == {"name": None, "tags": [], "notes": ""}
    with pytest.raises(ConfigError, match="^notes: must be one line"):
        build_labels("a", [], "two\nlines")


def test_the_config_hash_leaves_labels_out_and_resume_keeps_a_renamed_job(tmp_path):
    from heli_cli.config.compose import compose_config
    from heli_cli.launch.job import config_hash, finished

    plain = compose_config('case="2"', "sim.T=0.1")
    named = compose_config('case="2"', "sim.T=0.1", "name=renamed", "tags=[x]", "notes=later")
    changed = compose_config('case="2"', "sim.T=0.2", "name=renamed")
    assert config_hash(plain) == config_hash(named) != config_hash(changed)
    (tmp_path / "metrics.json").write_text(json.dumps({"status": "ok", "provenance": {"config_hash": config_hash(plain)}}))
    assert finished(named, tmp_path) is not None  # renaming a finished job does not make it "changed"
    assert finished(changed, tmp_path) is None


def test_a_study_file_names_and_tags_its_runs(in_tmp):
    (in_tmp / "experiments").mkdir()
    (in_tmp / "experiments" / "labelled.yaml").write_text(
        "description: labels from a study file\noverrides:\n  - sim.T=0.1\n  - rerun.enabled=false\n"
        "  - name=from_study,other\n  - tags=[study,paper]\n"
        "tables:\n  - {name: by_name, columns: [name, tags], sort: [name], desc: true, formats: [csv]}\n")
    result = heli("experiment", "labelled")
    assert result.exit_code == 0, result.output
    payloads = [json.loads(p.read_text()) for p in sorted(in_tmp.glob("outputs/experiments/labelled/*/*/*/metrics.json"))]
    assert sorted(p["name"] for p in payloads) == ["from_study", "other"]
    assert all(p["tags"] == ["study", "paper"] for p in payloads)
    result = heli("table", "outputs", "-f", "csv", "-c", "name", "--where", "tags=study", "--sort", "name")
    assert result.stdout.splitlines() == ["name", "from_study", "other"]
    (table,) = in_tmp.glob("outputs/experiments/labelled/*/*/tables/by_name.csv")
    assert table.read_text().splitlines() == ["name,tags", 'other,"study,paper"', 'from_study,"study,paper"']


def test_a_study_table_sort_is_checked():
    from pathlib import Path

    from heli_cli.studies.spec import StudyError, parse

    with pytest.raises(StudyError, match=r"^tables\[0\]\.desc: must be true or false"):
        parse({"overrides": ["case=1"], "tables": [{"name": "t", "sort": ["x"], "desc": "yes"}]}, "s", Path("s.yaml"))


def test_the_folder_of_a_named_run_or_sweep(tmp_path):
    from heli_cli.launch.sweep import with_run_dir, with_sweep_dir

    assert with_run_dir(["case=2", "name=baseline"], tmp_path)[1].name.endswith("-baseline")
    assert with_sweep_dir(["-m", "case=1,2", "name=cmp"], tmp_path)[1].name.endswith("-cmp")
    for args in (["-m", "name=a,b"], ["case=2"], ["name=null"]):  # a sweep over names: they name the job folders
        folder = with_sweep_dir(args, tmp_path)[1]
        assert len(folder.name) == len("10-00-00-000000"), args
    given = with_run_dir(["name=x", f"hydra.run.dir={tmp_path / 'mine'}"], tmp_path)[1]
    assert given == tmp_path / "mine"  # a folder the user gives wins


def test_heli_runs_names_a_sweep_run_under_one_name(in_tmp):
    import yaml

    for stamp, task in (("10-00-00-000000-cmp", ["case=1,2", "name=cmp"]), ("11-00-00-000000", ["name=a,b"])):
        sweep = in_tmp / "outputs" / "sweeps" / "2026-01-02" / stamp
        sweep.mkdir(parents=True)
        (sweep / "multirun.yaml").write_text(yaml.safe_dump({"hydra": {"overrides": {"task": task}}}))
    result = heli("runs")
    assert result.exit_code == 0, result.output
    header, newer, older = result.stdout.splitlines()
    assert header.split()[3] == "name"
    assert "2026-01-02 11:00:00" in newer and " cmp " not in newer
    assert "2026-01-02 10:00:00" in older and " cmp " in older
