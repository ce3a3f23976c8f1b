"""Kinds come from a registry (issue 12, item 6): a new kind is one class and one option;
a kind nobody registered, at any depth, is refused naming the key and the allowed values."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hydra.core.config_store import ConfigStore

from heli_cli.config.build import build_experiment
from heli_cli.config.compose import check_overrides, compose_config
from heli_cli.config.envelope import EnvelopeOption
from heli_cli.config.kinds import KINDS, STORED, kind
from heli_cli.errors import ConfigError
from heli_cli.scenario.envelope import Bounds
from heli_cli.scenario.signals import Constant


@pytest.mark.parametrize("args,message", [
    (["envelope.lower.kind=banana"], "envelope.lower.kind: must be one of sinusoid, got 'banana'"),
    (["envelope.upper.kind=tube"], "envelope.upper.kind: must be one of sinusoid, got 'tube'"),
    (["envelope.kind=banana"], "envelope.kind: must be one of sinusoid, constant, tube, got 'banana'"),
    (["reference.kind=banana"], "reference.kind: must be one of sinusoid, constant, smooth_step, multisine"),
    (["disturbance.kind=banana"], "disturbance.kind: must be one of sinusoid, none, pulse, noise, sinusoid_plus_pulse"),
    (["controller.variant=banana"], "controller.variant: must be one of full, no_blf, no_sat_comp, pd, lqr"),
])
def test_an_unregistered_kind_is_refused_in_one_line(args, message):
    with pytest.raises(ConfigError) as info:
        check_overrides(args + ["sim.T=0.1"])
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_groups_are_typed_by_their_base():
    from omegaconf import OmegaConf

    cfg = compose_config("controller=pd", "envelope=tube")
    from heli_cli.config.controller import ControllerOption, PDConfig

    assert OmegaConf.get_type(cfg.controller) is PDConfig and issubclass(PDConfig, ControllerOption)
    assert issubclass(OmegaConf.get_type(cfg.envelope), EnvelopeOption)


@pytest.fixture
def band_kind():
    """A test envelope kind: one registered class, stored as an option (what its YAML file would be)."""

    @kind("envelope", "band")
    @dataclass
    class BandConfig(EnvelopeOption):
        kind: str = "band"
        half_width: float = 2.0

        @staticmethod
        def build(cfg, reference):
            return Bounds(Constant(np.full(2, -cfg.half_width)), Constant(np.full(2, cfg.half_width)))

    ConfigStore.instance().store(group="envelope", name="band", node={"defaults": ["base_band", "_self_"]})
    yield
    del KINDS["envelope"]["band"], STORED["envelope"]["base_band"]
    for name in ("band.yaml", "base_band.yaml"):
        ConfigStore.instance().repo["envelope"].pop(name, None)


def test_a_new_envelope_kind_is_one_class_and_one_option(band_kind):
    exp = build_experiment(compose_config("envelope=band", "envelope.half_width=1.9", "sim.T=0.1"))
    lower, upper, _, _ = exp.loop.envelope.evaluate(np.array([0.0, 0.05]))
    assert np.all(lower == -1.9) and np.all(upper == 1.9)
    with pytest.raises(ConfigError, match="envelope.kind: must be one of sinusoid, constant, tube, band"):
        build_experiment(compose_config("envelope=band", "envelope.kind=strip", "sim.T=0.1"))
