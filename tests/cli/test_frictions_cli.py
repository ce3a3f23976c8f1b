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


VERSION_LINE = r"heli \S+ \((commit [0-9a-f]{12}(, uncommitted changes)?|no git checkout)\)"


def test_version_names_the_commit():
    import re

    done = heli_main("--version")
    assert done.returncode == 0 and re.fullmatch(VERSION_LINE, done.stdout.strip())


def test_heli_version_lists_the_commit_and_the_libraries():
    import re
    from importlib.metadata import version

    done = heli_main("version")
    lines = done.stdout.splitlines()
    assert done.returncode == 0 and re.fullmatch(VERSION_LINE, lines[0])
    assert f"  hydra-core {version('hydra-core')}" in lines and f"  rerun-sdk {version('rerun-sdk')}" in lines


def _help_pages():
    import typer.main

    from heli_cli.cli.app import app

    group = typer.main.get_command(app)
    pages = [()]
    for name, command in group.commands.items():
        pages.append((name,))
        pages += [(name, sub) for sub in getattr(command, "commands", {})]
    return pages


@pytest.mark.parametrize("command", _help_pages(), ids=lambda c: " ".join(c) or "heli")
def test_help_shows_no_bool_type_and_keeps_its_brackets(command):
    import re

    done = heli_main(*command, "--help")
    assert done.returncode == 0
    assert "<bool>" not in done.stdout
    assert not re.search(r"[a-z] \.(\s|$)", done.stdout), done.stdout  # "[default: ...]" eaten as a Rich tag


def test_a_default_in_brackets_is_shown():
    text = " ".join(heli_main("table", "--help").stdout.replace("│", " ").split())
    assert "json [default: from --out, else md]." in text


def test_view_says_why_a_single_runs_recording_is_made(tmp_path, monkeypatch, capsys):
    from heli_cli.cli import view
    from heli_cli.launch import recordings

    run = tmp_path / "run"
    run.mkdir()
    (run / "metrics.json").write_text("{}")
    made = []
    monkeypatch.setattr(recordings, "make_recording", made.append)
    assert view.make_recordings([run]) == 1 and made == [run]
    line = capsys.readouterr().err.strip().splitlines()[0]
    assert line == ("making 1 recording from the run's time series "
                    "(its recording.rrd is not there, as after heli clean --recordings)")


def test_view_names_the_long_sweep_only_for_its_jobs(tmp_path):
    from heli_cli.cli.view import why_missing
    from heli_cli.launch.recordings import SWEEP_RECORDINGS_MAX

    long, short = tmp_path / "long", tmp_path / "short"
    for sweep, jobs in ((long, SWEEP_RECORDINGS_MAX + 1), (short, 2)):
        sweep.mkdir()
        (sweep / "multirun.yaml").write_text("{}")
        for num in range(jobs):
            (sweep / f"{num}_case=1").mkdir()
    assert why_missing([long / "0_case=1", long / "5_case=1"]) == (
        f"a sweep of more than {SWEEP_RECORDINGS_MAX} jobs leaves them to heli view")
    assert why_missing([short / "1_case=1"]) == "its recording.rrd is not there, as after heli clean --recordings"
    assert "or left by a sweep" in why_missing([long / "0_case=1", short / "0_case=1"])


def test_a_studys_help_states_its_size_and_time():
    done = heli_main("experiment", "rig", "--help")
    assert done.returncode == 0
    assert "size: 80 run(s); time: about 20 min" in done.stdout
    assert "controller=full,no_blf,no_sat_comp,pd,lqr" in done.stdout


def test_every_shipped_study_states_a_time():
    from heli_cli.studies.spec import available, load

    for name in available():
        study = load(name)
        assert study.runs >= 1 and study.estimate.startswith("about "), name
