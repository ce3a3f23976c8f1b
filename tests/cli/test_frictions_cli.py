"""The command line's daily frictions (issue 28): whole hints, the nearest key, ..."""

from __future__ import annotations

import pytest

from in_process import heli_main


def _error_line(done) -> str:
    assert done.returncode != 0 and done.stdout == ""
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    return lines[0]


def test_a_sweep_value_in_one_run_gets_hydras_whole_hint(tmp_path):
    line = _error_line(heli_main("run", "case=1", "sim.T=1,2", cwd=tmp_path))
    assert "sim.T=1,2" in line
    assert "use key=[value1,value2]" in line
    assert "quote the value" in line
    assert "add --multirun" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("override", "nearest"), [
    ("controler=full", "(did you mean controller?)"),
    ("controller.c11=3", "(did you mean c1?)"),
    ("controller=ful", "(did you mean full?)"),
])
def test_an_unknown_key_or_option_names_the_nearest(tmp_path, override, nearest):
    line = _error_line(heli_main("run", override, cwd=tmp_path))
    assert line.startswith(f"heli: error: {override.split('=')[0]}")
    assert nearest in line
    assert "allowed" in line


def test_a_word_near_nothing_gets_no_guess(tmp_path):
    line = _error_line(heli_main("run", "zzzzqqq=1", cwd=tmp_path))
    assert "did you mean" not in line and "allowed keys" in line
