"""Hydra's Optuna sweeper (``pip install 'heli[tune]'``) admitted by heli's guard: its sampler presets and plain fields
open, its storage, its custom search space and any ``_target_`` refused; the basic sweeper and launcher still run."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app

pytest.importorskip("hydra_plugins.hydra_optuna_sweeper")


def heli(*args: str):
    return CliRunner().invoke(app, list(args))


@pytest.mark.parametrize("override, message", [
    ("hydra/sweeper=nevergrad", "hydra/sweeper=nevergrad: unknown option; allowed: heli, basic, optuna"),
    ("hydra.sweeper.storage=sqlite:///x.db", "hydra.sweeper.storage: not a sweeper field"),
    ("hydra.sweeper.custom_search_space=os.system", "hydra.sweeper.custom_search_space: not a sweeper field"),
    ("hydra.sweeper.sampler={_target_:os.system}", "hydra.sweeper.sampler: a value with a _target_ is refused"),
])
def test_the_guard_refuses_in_one_line(in_tmp, override, message):
    result = heli("run", "-m", "case=1,2", override, "sim.T=0.3", "rerun.enabled=false")
    assert result.exit_code == 2
    assert message in result.output and len(result.output.strip().splitlines()) == 1, result.output


def test_basic_sweeper_on_the_basic_launcher(in_tmp):
    result = heli("run", "-m", "case=1,2", "hydra/sweeper=basic", "hydra/launcher=basic", "sim.T=0.3",
                  "rerun.enabled=false", "hydra.sweep.dir=sw")
    assert result.exit_code == 0, result.output
    assert sorted(p.name.split("_", 1)[0] for p in (in_tmp / "sw").iterdir() if (p / "metrics.json").is_file()) == ["0", "1"]


def test_the_optuna_node_passes_the_guard_with_a_sampler_preset_and_no_storage():
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from omegaconf import open_dict

    from heli_cli.config.guard import GuardError, check_hydra_node
    from heli_cli.config.schema import register

    register()
    GlobalHydra.instance().clear()
    with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
        hydra_cfg = compose("config", ["hydra/sweeper=optuna", "hydra/sweeper/sampler=random", "hydra.sweeper.sampler.seed=0",
                                       "hydra.sweeper.n_trials=3"], return_hydra_config=True).hydra
    GlobalHydra.instance().clear()
    check_hydra_node(hydra_cfg)
    assert hydra_cfg.sweeper.sampler._target_ == "optuna.samplers.RandomSampler" and hydra_cfg.sweeper.n_trials == 3
    with open_dict(hydra_cfg):  # what a --config-dir could bring
        hydra_cfg.sweeper.storage = "sqlite:////tmp/x.db"
    with pytest.raises(GuardError, match="hydra.sweeper.storage: must be null"):
        check_hydra_node(hydra_cfg)
    with open_dict(hydra_cfg):
        hydra_cfg.sweeper.storage = None
        hydra_cfg.sweeper.sampler._target_ = "os.system"
    with pytest.raises(GuardError, match="hydra.sweeper.sampler._target_: 'os.system' is not a sampler heli allows"):
        check_hydra_node(hydra_cfg)
