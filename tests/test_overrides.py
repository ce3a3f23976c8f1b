"""The override grammar against Hydra's own parser: what heli splits, quotes and names is what Hydra reads."""

from __future__ import annotations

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
