"""How heli's Slurm launcher groups a sweep's jobs into array tasks (no cluster needed)."""

from __future__ import annotations

import math

import pytest

from hydra_plugins.heli_plugins.slurm_launcher import MAX_ARRAY_TASKS, group_size


@pytest.mark.parametrize("jobs, tasks", [(24, 24), (256, 256), (600, 200), (10_000, 250), (1_000_000, 256)])
def test_the_default_makes_a_few_hundred_tasks_at_most(jobs, tasks):
    assert math.ceil(jobs / group_size(jobs, None)) == tasks


def test_a_given_size_is_kept_unless_the_array_would_be_too_long():
    assert group_size(600, 60) == 60 and math.ceil(600 / 60) == 10
    assert group_size(600, 1) == 1
    assert math.ceil(5_000 / group_size(5_000, 1)) <= MAX_ARRAY_TASKS  # 5000 one-job tasks exceed MaxArraySize


def test_the_slurm_preset_is_heli_s_grouped_launcher(compose_cfg):
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.schema import register

    register()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
            cfg = compose("config", overrides=["hydra/launcher=slurm", "hydra.launcher.jobs_per_task=7"],
                          return_hydra_config=True)
    finally:
        GlobalHydra.instance().clear()
    assert cfg.hydra.launcher._target_ == "hydra_plugins.heli_plugins.slurm_launcher.GroupedSlurmLauncher"
    assert cfg.hydra.launcher.jobs_per_task == 7 and cfg.hydra.launcher.submitit_folder.endswith(".submitit/%j")
