"""A Monte Carlo study that varies nothing is refused; one that varies something says what (issue 16, item 5)."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app


@pytest.mark.parametrize("extra", [[], ["mc.plant_spread=0.2", "mc.parameters=[]"]])
def test_a_study_of_identical_runs_is_refused_in_one_line(in_tmp, extra):
    res = CliRunner().invoke(app, ["run", "case=1", "mc.n=200", "sim.T=0.1", *extra])
    assert res.exit_code == 2 and "Traceback" not in res.output
    assert res.output.startswith("heli: error: mc.n:") and "nothing varies" in res.output
    assert res.output.strip().count("\n") == 0
    assert not (in_tmp / "outputs").exists()


def test_the_summary_says_what_was_varied(in_tmp):
    res = CliRunner().invoke(app, ["run", "case=1", "mc.n=3", "mc.plant_spread=0.1", "mc.parameters=[M_o,l_o]",
                                   "mc.disturbance_phase=true", "sim.T=0.1", "rerun.enabled=false"])
    assert res.exit_code == 0, res.output
    assert "varied: plant M_o, l_o within +-10 %; disturbance phase uniform in [0, 2 pi)" in res.output
    (summary,) = in_tmp.glob("outputs/runs/*/*/mc_summary.json")
    assert json.loads(summary.read_text())["varied"].startswith("plant M_o, l_o within +-10 %")
