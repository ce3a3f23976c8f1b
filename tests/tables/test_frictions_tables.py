"""heli table's daily frictions (issue 28): an unknown --out suffix, the path column, units in study tables."""

from __future__ import annotations

import shutil

import pytest
import yaml

from tests.tables.test_diff_and_columns import heli, make_job, md_rows


@pytest.fixture
def two_sweeps(tmp_path, monkeypatch):
    for name in ("a", "b"):
        sw = tmp_path / name
        sw.mkdir()
        (sw / "multirun.yaml").write_text(yaml.safe_dump({"hydra": {"overrides": {"task": ["sim.T=1,2"]}}}))
        for num in range(2):
            make_job(sw / f"{num}_sim.T={num + 1}", [f"sim.T={num + 1}"], 0.1 * (num + 1), t=num + 1.0)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_an_unknown_out_suffix_is_refused_naming_the_allowed(two_sweeps):
    result = heli("table", "a", "--out", "t.xlsx")
    assert result.exit_code == 2 and not (two_sweeps / "t.xlsx").exists()
    line = result.stderr.strip()
    assert line.startswith("heli: error: --out: t.xlsx: unknown suffix '.xlsx'") and "\n" not in line
    assert ".csv" in line and ".tex" in line and "--format" in line
    assert heli("table", "a", "--out", "t.xlsx", "--format", "csv").exit_code == 0  # a named format is taken


def test_one_sweeps_table_has_no_path_column_several_sweeps_have_it(two_sweeps):
    one = md_rows(heli("table", "a").stdout, "  job")[0]
    assert one == ["job", "sim.T", "status", "rmse_z1_1 [rad]", "rmse_z1_2 [rad]"]
    tex = heli("table", "a", "-f", "latex").stdout
    assert "sweep" not in tex and str(two_sweeps) not in tex
    both = md_rows(heli("table", "a", "b").stdout, "sweep")[0]
    assert both[:2] == ["sweep", "job"]


def test_a_studys_markdown_and_latex_tables_carry_units(two_sweeps):
    from heli_cli.cli.experiment import write_tables
    from heli_cli.studies.spec import Study, TableSpec

    study = Study(name="s", path="s.yaml", description="", overrides=(),
                  tables=(TableSpec(name="cases", columns=("sim.T", "rmse_z1_1"), formats=("csv", "md", "latex")),))
    context = write_tables(study, two_sweeps / "a")
    out = two_sweeps / "a" / "tables"
    assert "rmse_z1_1 [rad]" in (out / "cases.md").read_text()
    assert r"rmse\_z1\_1 [rad]" in (out / "cases.tex").read_text()
    assert (out / "cases.csv").read_text().splitlines()[0] == "sim.T,rmse_z1_1"  # data keeps the bare names
    assert list(context.tables["cases"].columns) == ["sim.T", "rmse_z1_1"]
    shutil.rmtree(out)


def test_diff_gives_the_input_metrics_and_dhat_units_and_counts_whole(tmp_path, monkeypatch):
    import json

    for name, scale in (("A", 1), ("B", 3)):
        make_job(tmp_path / name, [], 0.1)
        payload = json.loads((tmp_path / name / "metrics.json").read_text())
        payload["metrics"].update(violations_1=scale - 1, control_energy_1=2.5 * scale, total_variation_u_1=1.5 * scale,
                                  Dhat_peak=0.25 * scale, Dhat_final=0.125 * scale)
        (tmp_path / name / "metrics.json").write_text(json.dumps(payload))
    monkeypatch.chdir(tmp_path)
    result = heli("diff", "A", "B")
    assert result.exit_code == 0, result.output
    rows = {row[0]: row[1:] for row in md_rows(result.stdout, "metric")[1:]}
    assert rows["control_energy_1"] == ["V^2 s", "2.5000", "7.5000", "5.0000", "2.0000"]
    assert rows["total_variation_u_1"][0] == "V"
    assert rows["Dhat_peak"][0] == rows["Dhat_final"][0] == "rad/s^2"
    assert rows["violations_1"] == ["", "0", "2", "2", "--"]  # a count, whole; no relative change from 0
    assert rows["rmse_z1_1"] == ["rad", "0.1000", "0.1000", "0.0000", "0.0000"]
