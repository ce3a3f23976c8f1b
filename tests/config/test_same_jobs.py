"""A sweep whose jobs compose to the same config names each such pair before it runs (issue 28)."""

from __future__ import annotations

from heli_cli.config.compose import compose_config
from heli_cli.config.plan import config_hash
from heli_cli.launch.run import prepare


def test_jobs_of_one_config_are_named_with_their_hash(capsys):
    prepare(["-m", "case=1,2,3", "controller=full,no_blf"])
    lines = capsys.readouterr().err.strip().splitlines()
    full = config_hash(compose_config('case="1"', "controller=full"))
    no_blf = config_hash(compose_config('case="1"', "controller=no_blf"))
    assert lines == [
        f"heli: warning: jobs 'case=1 controller=full' and 'case=2 controller=full' compose to the same config "
        f"(config hash {full}): the sweep runs it twice",
        f"heli: warning: jobs 'case=1 controller=no_blf' and 'case=2 controller=no_blf' compose to the same config "
        f"(config hash {no_blf}): the sweep runs it twice",
    ]
    assert config_hash(compose_config('case="2"', "controller=full")) == full


def test_jobs_that_differ_only_in_labels_are_named_and_distinct_jobs_are_not(capsys):
    prepare(["-m", "case=1,3", "controller=full,no_blf", "name=a,b"])
    err = capsys.readouterr().err
    assert "compose to the same config" in err  # a label is left out of the hash: name=a,b repeats each job
    prepare(["-m", "case=1,3", "controller=full,no_blf"])
    assert capsys.readouterr().err == ""
