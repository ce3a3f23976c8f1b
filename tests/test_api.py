"""The Python API (issue 16, item 8): the README's notebook example runs as written, and each call does what it says."""

from __future__ import annotations

import re

import numpy as np
import pytest
from typer.testing import CliRunner

import heli_cli as heli
from heli_cli.cli.app import app

from paths import ROOT

README = ROOT / "README.md"


def readme_example() -> str:
    section = README.read_text().split("## From Python (a notebook)", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_example_runs_as_written(in_tmp, capsys):
    assert CliRunner().invoke(app, ["run", "case=1", "sim.T=0.2", "output.summary=false"]).exit_code == 0
    exec(compile(readme_example(), "README.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == "no_blf" and printed[1].startswith("ok ") and printed[2].startswith("ok 0.2 ")


def test_compose_config_takes_the_cli_spelling_of_the_case():
    assert heli.compose_config("case=2").controller.variant == heli.compose_config('case="2"').controller.variant == "no_blf"
    assert heli.compose_config("case=3").controller.variant == "no_sat_comp"


def test_compose_config_names_a_bad_key():
    from heli_cli.errors import KeyedError

    with pytest.raises(KeyedError, match="sim.nope"):
        heli.compose_config("sim.nope=1")


def test_load_run_gives_back_what_heli_run_wrote(in_tmp):
    assert CliRunner().invoke(app, ["run", "case=1", "sim.T=0.3", "controller.c1=[11,16]",
                                    "output.summary=false"]).exit_code == 0
    (folder,) = in_tmp.glob("outputs/runs/*/*")
    run = heli.load_run(folder)
    assert run.status == "ok" and list(run.config.controller.c1) == [11, 16]
    assert run.timeseries["t"].iloc[-1] == pytest.approx(0.3)
    traj = run.trajectory()
    # the metric of metrics.json recomputed from the time series it came with
    assert np.max(np.abs(traj["z1"][:, 0])) == pytest.approx(run.metrics["max_abs_z1_1"], rel=1e-12)
    table = heli.runs(in_tmp / "outputs")
    assert len(table) == 1 and table["status"].tolist() == ["ok"]


def test_simulate_equals_the_run_it_would_be(in_tmp):
    traj, metrics = heli.simulate("case=1", "sim.T=0.3")
    assert CliRunner().invoke(app, ["run", "case=1", "sim.T=0.3", "output.summary=false"]).exit_code == 0
    (folder,) = in_tmp.glob("outputs/runs/*/*")
    assert heli.load_run(folder).metrics["rmse_z1_1"] == metrics["rmse_z1_1"]
    assert np.array_equal(heli.load_run(folder).timeseries["u_1"].to_numpy(), traj["u"][:, 0])


def test_a_folder_that_is_no_run_is_refused(tmp_path):
    from heli_cli.errors import KeyedError

    with pytest.raises(KeyedError, match="not a heli run folder"):
        heli.load_run(tmp_path)
