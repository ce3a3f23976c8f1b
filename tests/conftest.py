"""Shared fixtures: composing configs the way `heli run` does, and building experiments."""

from __future__ import annotations

import pytest

from heli_cli.config.build import build_experiment
from heli_cli.config.compose import compose_config


@pytest.fixture
def compose_cfg():
    return compose_config


@pytest.fixture
def experiment_for():
    def make(*overrides: str):
        return build_experiment(compose_config(*overrides))

    return make


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """Run the test in its own empty working directory (heli writes ./outputs there)."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def fail_variant(monkeypatch):
    """``fail_variant("no_blf")``: every job whose controller is that variant raises in its simulation (a test hook)."""
    import heli_cli.launch.job as job

    real = job.simulate_experiment

    def install(variant: str) -> None:
        def flaky(experiment, progress=None):
            if experiment.loop.controller.variant == variant:
                raise RuntimeError("planned failure (test hook)")
            return real(experiment, progress)

        monkeypatch.setattr(job, "simulate_experiment", flaky)

    return install
