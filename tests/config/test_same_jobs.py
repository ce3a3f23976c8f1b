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


def test_many_repeated_jobs_are_named_up_to_a_limit_then_counted(capsys):
    from heli_cli.config.same_jobs import NAMED_PAIRS

    prepare(["-m", "case=1,3", "controller=full", "name=a,b,c,d,e,f,g,h"])  # 16 jobs of 2 configs: 14 repeats
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == NAMED_PAIRS + 1
    assert lines[-1] == f"heli: warning: and {14 - NAMED_PAIRS} more job(s) compose to the config of an earlier job"
