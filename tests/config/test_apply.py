"""``config.apply``: a job's value overrides applied to a composed base as Hydra applies them, through public API.

The reference is ``hydra.compose`` itself: the base composed with the group choices
alone, the value overrides applied with ``apply_overrides``, must equal Hydra's
composition of the whole list, and an override Hydra refuses must be refused with
Hydra's exception type and message.
"""

from __future__ import annotations

import pickle

import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from omegaconf import OmegaConf

from heli_cli.config.apply import apply_overrides, override_dirname
from heli_cli.config.schema import register

#: (group choices, value overrides): assignments, a merged mapping, a list, an added and a forced key, deletions
LISTS = [
    (['case="2"'], ["sim.T=5", "controller.c1=[3,4]", "plant.M_o=1.2"]),
    (["controller=pd"], ["+controller.nominal.M_o=1.1", "++sim.T=2.5", "++sim.extra_key=1"]),
    (["envelope=tube"], ["sim.T=${sim.dt}", "initial={x1: [0.1, 0.2]}", "~notes"]),
    ([], ["tags=[a,b]", "+labels.x=1", "+labels.y=2", "~tags=[a,b]", "~labels.x"]),
]
#: value overrides Hydra refuses, each for its own reason
REFUSED = ["nope=1", "+sim.T=3", "~sim.nope", "~sim.T=99", "sim.T=fast", "name@pkg=1", "controller.c1=3"]


@pytest.fixture(scope="module")
def hydra_compose():
    register()
    GlobalHydra.instance().clear()
    composed = {}

    def hydras(overrides):
        """Hydra's composition of ``overrides`` (each list composed once: a fresh copy every call), or its error."""
        key = tuple(overrides)
        if key not in composed:
            try:
                composed[key] = pickle.dumps(compose(config_name="config", overrides=list(overrides)))
            except Exception as exc:  # noqa: BLE001  (the reference error, raised again on every call)
                composed[key] = exc
        if isinstance(composed[key], Exception):
            raise composed[key]
        return pickle.loads(composed[key])

    with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
        yield hydras
    GlobalHydra.instance().clear()


def _parsed(lines):
    return OverridesParser.create().parse_overrides(lines)


@pytest.mark.parametrize("choices,values", LISTS, ids=lambda v: " ".join(v) or "-")
def test_applied_to_the_base_of_the_choices_the_config_is_hydras(hydra_compose, choices, values):
    cfg = hydra_compose(choices)
    apply_overrides(cfg, _parsed(values))
    assert OmegaConf.to_container(cfg, resolve=False) == OmegaConf.to_container(hydra_compose([*choices, *values]),
                                                                                resolve=False)


@pytest.mark.parametrize("line", REFUSED)
def test_a_refused_override_raises_hydras_error_word_for_word(hydra_compose, line):
    with pytest.raises(Exception) as hydras:
        hydra_compose([line])
    with pytest.raises(type(hydras.value)) as ours:
        apply_overrides(hydra_compose([]), _parsed([line]))
    assert str(ours.value) == str(hydras.value)
    assert type(ours.value.__cause__) is type(hydras.value.__cause__)


def test_the_folder_name_is_hydras_override_dirname(hydra_compose):
    lines = ["sim.T=5", "+tags=[a]", 'case="2"', "controller.c1=[3,4]", "~notes"]
    hydra = compose(config_name="config", overrides=[*lines, "hydra.job.config.override_dirname.kv_sep=:",
                                                     "hydra.job.config.override_dirname.item_sep=/",
                                                     "hydra.job.config.override_dirname.exclude_keys=[sim.T]"],
                    return_hydra_config=True).hydra
    assert override_dirname(_parsed(lines), kv_sep=":", item_sep="/", exclude_keys=["sim.T"]) == hydra.job.override_dirname
    assert hydra.job.override_dirname == '+tags:[a]/case:"2"/controller.c1:[3,4]/~notes'
