"""The kept shortcuts of one ``heli run``'s start (``cli/run_start.py``): the collector paused for one run, typer's
parsing skipped where it would hand the arguments through unchanged."""

from __future__ import annotations

import gc

import pytest
from typer.testing import CliRunner


def test_a_single_run_pauses_the_collector_and_a_sweep_keeps_it(monkeypatch):
    from heli_cli.cli.app import app
    from heli_cli.launch import run as launch_run
    from heli_cli.launch import sweep
    from heli_cli.launch.run import RunOutcome

    seen = {}

    def single(args):
        seen["single"] = gc.isenabled()
        return RunOutcome(None, {"status": "ok", "error": None, "run_dir": "x"})

    def many(args, ahead=None):
        seen["sweep"] = gc.isenabled()
        return None

    monkeypatch.setattr(launch_run, "run_single", single)
    monkeypatch.setattr(sweep, "run_sweep", many)
    monkeypatch.setattr(sweep, "report", lambda outcome: None)
    assert gc.isenabled()
    runner = CliRunner()
    assert runner.invoke(app, ["run", "case=1"]).exit_code == 0
    assert seen.pop("single") is False and gc.isenabled()
    assert runner.invoke(app, ["run", "-m", "case=1,2"]).exit_code == 0
    assert seen.pop("sweep") is True and gc.isenabled()


@pytest.mark.parametrize("args", [
    ["case=1"], [], ["-m", "case=1,2", "--cfg", "job", "x=1"], ["--multirun", "a=1", "-cd", "/tmp", "b=2"],
    ["-sc", "query=bash"], ["--hydra-help"], ["a", "-", "--info", "all"], ["--cfg=job", "a=1"], ["-mcase=1"],
    ["controller.c1=[10,15]", "+x='-h'"],
])
def test_heli_run_hands_over_what_typer_would(monkeypatch, args):
    from heli_cli.cli import app as cli
    from heli_cli.cli.run_start import plain_run_arguments

    seen = []
    monkeypatch.setattr(cli, "run_arguments", lambda arguments, resume=None, max_jobs=cli.MAX_JOBS:
                        seen.append((arguments, resume, max_jobs)))
    assert CliRunner().invoke(cli.app, ["run", *args]).exit_code == 0
    assert plain_run_arguments(["run", *args], {}) == seen[0][0] == args and seen[0][1:] == (None, cli.MAX_JOBS)


@pytest.mark.parametrize("args", [["-h"], ["case=1", "--help"], ["-mh"], ["--resume", "x"], ["--resume=x", "-m"],
                                  ["a=1", "--", "b=2"], ["-m", "a=1,2", "--max-jobs", "5"]])
def test_typer_parses_heli_run_when_its_own_options_are_there(args):
    from heli_cli.cli.run_start import plain_run_arguments

    assert plain_run_arguments(["run", *args], {}) is None


def test_typer_parses_other_commands_and_shell_completion():
    from heli_cli.cli.run_start import plain_run_arguments

    assert plain_run_arguments(["table", "outputs"], {}) is None
    assert plain_run_arguments(["--version"], {}) is None
    assert plain_run_arguments(["run", "case=1"], {"_HELI_COMPLETE": "complete_bash"}) is None
    assert plain_run_arguments(["run", "case=1"], {"HOME": "/root"}) == ["case=1"]
