"""Hydra's Optuna sweeper (``pip install 'heli[tune]'``) admitted by heli's guard: its sampler presets and plain fields
open, its storage, its custom search space, any ``_target_`` and a direction but ``minimize`` refused; the basic
sweeper and launcher still run. A study minimises the jobs' ``objective`` (a metric of metrics.json, +inf for a job
that is not ``ok``): it runs ``n_trials`` jobs, whatever the size of its choices, and heli's check composes the
swept keys at their bounds, not as a grid."""

from __future__ import annotations

import json
import math

import pytest
import yaml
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


#: A 4-trial study of the random sampler, seeded, on a pitch gain; short runs without recordings.
STUDY = ("hydra/sweeper=optuna", "hydra/sweeper/sampler=random", "hydra.sweeper.sampler.seed=0", "hydra.sweeper.n_trials=4",
         "sim.T=0.5", "rerun.enabled=false", "hydra.sweep.dir=sw")


def _jobs(sweep):
    return [p for p in sweep.iterdir() if p.is_dir() and not p.name.startswith(".")]


def test_optuna_minimises_the_objective_over_the_job_folders(in_tmp):
    result = heli("run", "-m", *STUDY, "controller.c1.0=interval(5,20)", "objective=rmse_z1_1")
    assert result.exit_code == 0, result.output
    sweep = in_tmp / "sw"
    jobs = _jobs(sweep)
    assert len(jobs) == 4 and "4 job(s): 4 ok" in result.output and "never ran" not in result.output
    assert all(f"{k}/4 " in result.output for k in range(1, 5))
    payloads = [json.loads((job / "metrics.json").read_text()) for job in jobs]
    best = yaml.safe_load((sweep / "optimization_results.yaml").read_text())
    rmse = {float(dict(o.split("=", 1) for o in p["overrides"])["controller.c1.0"]): p["metrics"]["rmse_z1_1"]
            for p in payloads}
    assert len(rmse) == 4 and all(5 <= c1 <= 20 for c1 in rmse)
    assert best["best_value"] == pytest.approx(min(rmse.values()), rel=1e-12)
    assert rmse[best["best_params"]["controller.c1.0"]] == pytest.approx(best["best_value"], rel=1e-12)
    assert "search: best controller.c1.0=" in result.output


def test_a_choice_larger_than_the_trials_runs_the_trials(in_tmp):
    result = heli("run", "-m", *STUDY, "controller.c1.0=choice(5,10,15,20,25,30)", "objective=rmse_z1_2")
    assert result.exit_code == 0, result.output
    assert len(_jobs(in_tmp / "sw")) == 4
    assert "4 job(s)" in result.output and "never ran" not in result.output


@pytest.mark.parametrize("overrides, message", [
    (("objective=nope",), "objective: 'nope' is not a metric a sweep minimises; allowed: rmse_z1_1, rmse_z1_2,"),
    ((), "objective: a search sweep (hydra/sweeper=optuna) minimises a metric: set objective=NAME; allowed: rmse_z1_1,"),
    (("objective=rmse_z1_1", "controller.c1.0=interval(-5,20)"), "controller.c1: must be > 0, got -5.0"),
    (("objective=rmse_z1_1", "hydra.sweeper.direction=maximize"), "hydra.sweeper.direction: must be minimize"),
])
def test_a_study_is_refused_in_one_line_before_anything_runs(in_tmp, overrides, message):
    result = heli("run", "-m", *STUDY, "controller.c1.0=interval(5,20)", *overrides)
    assert result.exit_code == 2
    assert message in result.output and len(result.output.strip().splitlines()) == 1, result.output
    assert not (in_tmp / "sw").exists()


def test_the_bounds_of_a_search_space_are_its_check():
    from heli_cli.overrides import search_bounds, search_trials

    assert search_bounds(["a=interval(5,20)", "b=range(1,10,3)", "c=choice(x,y)", "d=1"]) == [
        ["a=5.0", "b=1", "c=x", "d=1"], ["a=20.0", "b=1", "c=x", "d=1"], ["a=5.0", "b=10", "c=x", "d=1"],
        ["a=5.0", "b=1", "c=y", "d=1"]]
    assert search_trials(["hydra.sweeper.n_trials=4", "a=interval(5,20)"]) == 4
    assert search_trials(["hydra/sweeper/sampler=grid", "hydra.sweeper.n_trials=10", "a=1,2,3"]) == 3


def test_a_job_outside_the_envelope_returns_inf():
    from heli_cli.launch.task import objective_value

    assert objective_value({"status": "ok", "metrics": {"rmse_z1_1": 0.25}}, "rmse_z1_1") == 0.25
    assert objective_value({"status": "barrier_crossed", "metrics": {"rmse_z1_1": 0.1}}, "rmse_z1_1") == math.inf
    assert objective_value({"status": "ok", "metrics": {"rmse_z1_1": None}}, "rmse_z1_1") == math.inf
    value = objective_value({"status": "diverged", "metrics": {}}, "rmse_z1_1")
    assert (float(value), value.status) == (math.inf, "diverged")


def test_the_objective_leaves_the_config_hash_as_it_is():
    from heli_cli.config.compose import compose_config
    from heli_cli.config.plan import config_hash

    assert config_hash(compose_config("case=\"1\"")) == config_hash(compose_config("case=\"1\"", "objective=rmse_z1_1"))
