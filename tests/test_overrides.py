"""The override grammar against Hydra's own parser: what heli splits, quotes and names is what Hydra reads."""

from __future__ import annotations

import random

import pytest
from hydra.core.override_parser.overrides_parser import OverridesParser

from heli_cli.overrides import (is_hydra, key_of, label, override_dirname, quote_value, split_override, unquote,
                                value_of)

PARSER = OverridesParser.create()


@pytest.mark.parametrize("override", ["sim.T=5", "+disturbance.scale=0.5", "++rerun.enabled=false",
                                      "hydra/launcher=joblib", "controller@ctl=paper", "~rerun", "initial.x1=[0.1,-0.2]",
                                      "hydra.sweep.dir='/tmp/a b'"])
def test_key_of_is_hydras_key(override):
    parsed = PARSER.parse_override(override)
    assert key_of(override) == parsed.key_or_group + (f"@{parsed.package}" if parsed.package else "")
    assert key_of(override, package=False) == parsed.key_or_group
    assert is_hydra(override) == parsed.key_or_group.startswith(("hydra.", "hydra/"))


@pytest.mark.parametrize("text", ["plain", "/tmp/with space", "it's", 'say "hi"', "a,b", "x=y", "${oc.env:HOME}"])
def test_a_quoted_value_reads_back_as_the_text(text):
    override = f"hydra.run.dir={quote_value(text)}"
    assert PARSER.parse_override(override).value() == text
    assert unquote(value_of(override)) == text


def test_split_override_and_label():
    assert split_override('case="2"') == ("case", "2")
    assert split_override("~rerun") == ("rerun", None)
    assert split_override("+disturbance.scale= 0.5 ") == ("disturbance.scale", "0.5")
    assert label(['case="2"', "sim.T=10"]) == "case=2 sim.T=10" and label([]) == "defaults"


def test_override_dirname_is_hydras():
    """Hydra's own ``override_dirname`` for the same overrides (hydra.job.config.override_dirname defaults)."""
    from hydra._internal.config_loader_impl import get_overrides_dirname

    overrides = ["sim.T=5", "case=2", "controller@ctl=paper", "seed=3"]
    expected = get_overrides_dirname(PARSER.parse_overrides(overrides), exclude_keys=["seed", "controller"],
                                     item_sep=",", kv_sep="=")
    assert override_dirname(overrides, exclude_keys=["seed", "controller"]) == expected


@pytest.mark.parametrize("overrides", [
    [],
    ["case=1"],
    ['case="1","2","3"', "sim.T=0.2"],
    ["controller.c1=1,2", "sim.dt=0.01,0.02,0.05", "seed=range(3)"],
    ["a=1,2", "b=3", "a=5,6,7"],  # a key given twice: its first place, its last values
    ["+x.y=range(0,1,0.25)", "~rerun", "++z=[1,2]", "w={a:1,b:2}"],
    ["controller@c=paper,full", "controller/nominal=paper", "hydra/launcher=basic,batched"],
    ["s='a b','c,d'", 'q="x"', "e=", "n=null", "l=[a,'b c']", "t=choice(1,2)", "u=shuffle(1,2,3)"],
    ["r=range(5,0,-2)", "v=sort(3,1,2)", "f=1e-3,2.5,inf", "i=${oc.env:HOME}"],
])
def test_split_jobs_is_hydras_basic_sweeper(overrides):
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper

    from heli_cli.overrides import split_jobs

    random.seed(25)  # shuffle(...) draws its order from the random module, in Hydra's and in heli's split alike
    hydras = [job for batch in BasicSweeper.split_arguments(PARSER.parse_overrides(overrides), None) for job in batch]
    random.seed(25)
    assert split_jobs(overrides) == hydras


@pytest.mark.parametrize("overrides", [["a=1", "x=interval(0,1)"], ["x=tag(t,interval(0,1))"]])
def test_split_jobs_refuses_a_sweep_without_values_as_hydra_does(overrides):
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.errors import HydraException

    from heli_cli.overrides import split_jobs

    with pytest.raises(HydraException) as hydras:
        BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(overrides), None)
    with pytest.raises(HydraException) as helis:
        split_jobs(overrides)
    assert str(helis.value) == str(hydras.value) == "BasicSweeper does not support sweep type : INTERVAL_SWEEP"
