"""Shared helpers: compose a config the way `heli run` does and build its experiment."""

import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra

from heli_cli.config.build import build_experiment
from heli_cli.config.schema import register


@pytest.fixture(scope="session")
def experiment_for():
    register()

    def build(*overrides: str):
        GlobalHydra.instance().clear()
        with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
            cfg = compose("config", list(overrides))
        GlobalHydra.instance().clear()
        return build_experiment(cfg)

    return build
