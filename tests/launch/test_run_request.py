"""``heli run``'s command line read once (``launch.run.RunRequest``) and handed down the run path."""

from __future__ import annotations

import json
from collections import Counter

import pytest

from heli_cli.launch.run import RunRequest


@pytest.fixture
def splits(monkeypatch):
    """Every ``overrides.split_args`` call of the test, counted by the argument list it splits."""
    from heli_cli import overrides
    from heli_cli.config import compose

    seen: Counter = Counter()
    real = overrides.split_args

    def counted(args):
        seen[tuple(args)] += 1
        return real(args)

    monkeypatch.setattr(overrides, "split_args", counted)
    monkeypatch.setattr(compose, "split_args", counted)
    return seen


@pytest.mark.parametrize("args", [
    ["case=1", "sim.T=0.2", "rerun.enabled=false", "output.summary=false", "hydra.run.dir=one"],
    ["-m", "controller.rbf.seed=0,1", "sim.T=0.2", "rerun.enabled=false", "output.summary=false",
     "hydra.sweep.dir=sweep"],
])
def test_heli_run_splits_its_argument_list_once(args, splits, in_tmp):
    from in_process import heli_main

    done = heli_main("run", *args, cwd=in_tmp)
    assert done.returncode == 0, done.stderr
    folder = in_tmp / ("sweep" if "-m" in args else "one")
    assert list(folder.rglob("metrics.json"))  # it ran
    assert splits and max(splits.values()) == 1, splits


def test_a_request_tells_what_the_run_path_asks_of_its_command_line():
    sweep = RunRequest.parse(["-m", "case=1,2", "rerun.enabled=false", "hydra/sweeper=optuna", "--config-dir", "c"])
    assert sweep.args == ("-m", 'case="1","2"', "rerun.enabled=false", "hydra/sweeper=optuna", "--config-dir", "c")
    assert sweep.overrides == ('case="1","2"', "rerun.enabled=false", "hydra/sweeper=optuna")
    assert sweep.flags == {"--config-dir": "c"} and not sweep.prints
    assert sweep.multirun and sweep.search == "optuna" and not sweep.may_record and sweep.may_batch
    one = RunRequest.parse(["case=2", "hydra/launcher=basic", "--cfg", "job"])
    assert not one.multirun and one.search is None and one.prints and not one.may_record and not one.may_batch
    grid = RunRequest.parse(["-m", "controller.c1=[1,2],[3,4]", "sim.T=1,2,3"])
    assert grid.expected_jobs == 6 and grid.with_args(list(grid.args)) is grid


def test_a_folder_fixed_once_is_kept_without_reading_the_list_again(tmp_path):
    request, folder = RunRequest.parse(["-m", "a=1,2", "name=cmp"]).with_folder("hydra.sweep.dir", tmp_path)
    assert folder.parent.parent == tmp_path and folder.name.endswith("-cmp") and folder.is_absolute()
    assert request.args[-1] == f"hydra.sweep.dir={folder}"
    again, same = request.with_folder("hydra.sweep.dir", tmp_path / "elsewhere")
    assert again is request and same == folder


@pytest.mark.parametrize("args", [
    ["case=1", "sim.T=0.2"],
    ["case=2", "hydra.run.dir=rel/one", "name=base", "--config-dir", "c"],
    ["-m", "case=1,2", "hydra.sweep.dir=~/s", "hydra.sweep.dir=x", "-cd", "c", "sim.T=1"],
])
def test_a_request_given_its_folder_is_the_request_its_new_argument_list_reads_as(args, tmp_path):
    key = "hydra.sweep.dir" if "-m" in args else "hydra.run.dir"
    request, folder = RunRequest.parse(args).with_folder(key, tmp_path)
    assert request == RunRequest.parse(list(request.args))
    assert request.overrides[-1] == f"{key}={folder}" and folder.is_absolute()


def test_a_single_run_splits_its_command_line_once_in_all(splits, in_tmp):
    from in_process import heli_main

    done = heli_main("run", "case=1", "sim.T=0.2", "rerun.enabled=false", "output.summary=false", cwd=in_tmp)
    assert done.returncode == 0, done.stderr
    assert sum(splits.values()) == 1, splits


def test_a_folder_fixed_after_the_parse_keeps_it_equal_to_a_parse_of_the_new_list(tmp_path):
    from heli_cli.config.hydra_args import args_parser
    from heli_cli.overrides import parse_hydra_args

    first = RunRequest.parse(["case=2", "--config-dir", "c", "hydra.run.dir=rel", "name=b", "-cn", "config"])
    first.hydra_args  # parsed before the folder is fixed, as heli run's check does
    request, _ = first.with_folder("hydra.run.dir", tmp_path)
    assert vars(request.hydra_args) == vars(parse_hydra_args(list(request.args), args_parser()))


def test_a_single_run_reads_its_flags_with_hydras_parser_once(monkeypatch, in_tmp):
    from heli_cli import overrides
    from heli_cli.config import compose
    from in_process import heli_main

    calls = []
    real = overrides.parse_hydra_args

    def counted(args, parser):
        calls.append(list(args))
        return real(args, parser)

    monkeypatch.setattr(overrides, "parse_hydra_args", counted)
    monkeypatch.setattr(compose, "parse_hydra_args", counted)
    done = heli_main("run", "case=1", "sim.T=0.2", "rerun.enabled=false", "output.summary=false", cwd=in_tmp)
    assert done.returncode == 0, done.stderr
    assert len(calls) == 1, calls
