"""Named studies: shipped study files are valid, a study runs a sweep and writes its tables."""

from __future__ import annotations

import textwrap

import pandas as pd
import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.studies.spec import StudyError, available, load


def heli(*args: str):
    return CliRunner().invoke(app, list(args))


def only_sweep(root):
    sweeps = [p.parent for p in root.rglob("multirun.yaml")]
    assert len(sweeps) == 1
    return sweeps[0]


@pytest.mark.parametrize("name", ["paper_cases", "gain_seeds", "envelope_width"])
def test_shipped_studies_load_and_their_sweeps_pass_validation(name):
    from heli_cli.config.compose import check_overrides
    from heli_cli.overrides import quote_case

    study = load(name)
    assert study.tables and study.description
    check_overrides(["-m", *quote_case(list(study.overrides))])


def test_paper_cases_writes_every_format(in_tmp):
    result = heli("experiment", "paper_cases", "sim.T=0.2")
    assert result.exit_code == 0, result.output
    tables = only_sweep(in_tmp / "outputs" / "experiments" / "paper_cases") / "tables"
    assert sorted(p.name for p in tables.iterdir()) == sorted(f"paper_cases.{e}" for e in ("csv", "md", "tex", "parquet"))
    csv = pd.read_csv(tables / "paper_cases.csv")
    assert csv["case"].tolist() == [1, 2, 3] and csv.columns[:2].tolist() == ["case", "status"]
    assert list(csv.columns) == list(load("paper_cases").tables[0].columns)
    pd.testing.assert_frame_equal(pd.read_parquet(tables / "paper_cases.parquet"), pd.read_csv(tables / "paper_cases.csv"),
                                  check_dtype=False)
    assert r"rmse\_z1\_1" in (tables / "paper_cases.tex").read_text()
    assert "paper_cases:" in result.stdout  # the print_table step


def test_gain_study_groups_over_seeds(in_tmp):
    result = heli("experiment", "gain_seeds", "sim.T=0.1", "controller.c1=[10.0,15.0]", "controller.rbf.seed=0,1")
    assert result.exit_code == 0, result.output
    tables = only_sweep(in_tmp / "outputs" / "experiments") / "tables"
    grouped = pd.read_csv(tables / "gain_seeds.csv")
    jobs = pd.read_csv(tables / "gain_seeds_jobs.csv")
    assert grouped["n"].tolist() == [2] and len(jobs) == 2 and sorted(jobs["controller.rbf.seed"]) == [0, 1]
    assert grouped.loc[0, "rmse_z1_1_mean"] == pytest.approx(jobs["rmse_z1_1"].mean())
    assert grouped.loc[0, "rmse_z1_1_std"] == pytest.approx(jobs["rmse_z1_1"].std(ddof=1))


def test_envelope_width_study_runs(in_tmp):
    result = heli("experiment", "envelope_width", "sim.T=0.1")
    assert result.exit_code == 0, result.output
    table = pd.read_csv(only_sweep(in_tmp / "outputs") / "tables" / "envelope_width.csv")
    assert table["envelope.lower_width"].tolist() == ["[0.7,0.7]", "[1.0,1.0]", "[1.5,1.5]"]


def test_a_local_study_with_its_own_post_step(in_tmp, monkeypatch):
    from heli_cli.studies import steps

    (in_tmp / "experiments").mkdir()
    (in_tmp / "experiments" / "tiny.yaml").write_text(textwrap.dedent("""
        description: two cases, short
        overrides:
          - case=1,2
          - sim.T=0.2
        tables:
          - {name: t, columns: [case, rmse_z1_1], where: [case=2], formats: [json]}
        post: [mark]
    """))
    (in_tmp / "mystep.py").write_text(textwrap.dedent("""
        def mark(context):
            (context.out_dir / "marked.txt").write_text(str(len(context.table)) + " " + ",".join(context.tables))
    """))
    monkeypatch.syspath_prepend(str(in_tmp))
    monkeypatch.setitem(steps.STEPS, "mark", "mystep:mark")
    assert "tiny" in available()
    result = heli("experiment", "tiny")
    assert result.exit_code == 0, result.output
    tables = only_sweep(in_tmp / "outputs") / "tables"
    assert (tables / "marked.txt").read_text() == "2 t"
    assert pd.read_json(tables / "t.json")["case"].tolist() == [2]


def test_bad_studies_are_one_line_exit_2(in_tmp):
    (in_tmp / "experiments").mkdir()
    cases = {
        "typo": ("overrides: [case=1]\ntabels: []\n", "tabels: unknown key"),
        "fmt": ("overrides: [case=1]\ntables: [{name: a, formats: [xls]}]\n", "tables[0].formats"),
        "step": ("overrides: [case=1]\npost: [nope]\n", "post: unknown step"),
        "empty": ("description: nothing\n", "overrides"),
        "flow": ("overrides: [case=1,7]\n", "YAML splits"),
        "badcfg": ("overrides:\n  - case=1,7\n", "case"),
    }
    for name, (text, word) in cases.items():
        (in_tmp / "experiments" / f"{name}.yaml").write_text(text)
        result = heli("experiment", name)
        assert result.exit_code == 2, (name, result.output)
        assert word in result.stderr and result.stderr.count("\n") == 1, (name, result.stderr)
    result = heli("experiment", "no_such_study")
    assert result.exit_code == 2 and "paper_cases" in result.stderr
    assert not (in_tmp / "outputs").exists(), "nothing may be written for bad input"
    with pytest.raises(StudyError):
        load("../etc/passwd")


def test_experiment_resume_finishes_a_failed_job_and_writes_the_tables(in_tmp, monkeypatch, fail_variant):
    fail_variant("no_sat_comp")  # case 3
    result = heli("experiment", "paper_cases", "sim.T=0.2")
    assert result.exit_code == 1 and "1 of 3 job(s) failed" in result.stderr
    sweep = only_sweep(in_tmp / "outputs")
    assert pd.read_csv(sweep / "tables" / "paper_cases.csv")["status"].tolist() == ["ok", "ok", "error"]
    monkeypatch.undo()
    result = heli("experiment", "paper_cases", "--resume", str(sweep))
    assert result.exit_code == 0, result.output
    assert pd.read_csv(sweep / "tables" / "paper_cases.csv")["status"].tolist() == ["ok", "ok", "ok"]
