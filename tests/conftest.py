"""Shared fixtures: composing configs the way `heli run` does, and building experiments."""

from __future__ import annotations

import pytest
from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra

from heli_cli.config.build import build_experiment
from heli_cli.config.schema import register


def compose_config(*overrides: str):
    """Compose heli's config with overrides (``case="1"`` style for the case group)."""
    register()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


@pytest.fixture
def compose_cfg():
    return compose_config


@pytest.fixture
def experiment_for():
    def make(*overrides: str):
        return build_experiment(compose_config(*overrides))

    return make
