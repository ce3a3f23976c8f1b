"""A sweep composes each set of group choices once: the check composes it as the launcher will, and the batched
launcher takes that composition (``CheckedSweep.keep``/``composed``) instead of composing it again, only when
everything Hydra's result depends on is the same (``config.compose.composition_key``, the ``env_copy`` values)."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from in_process import heli_main


def _loader_class():
    """The class of the config loader Hydra's app uses (a ``hydra.core.config_loader.ConfigLoader``)."""
    from hydra.core.config_loader import ConfigLoader
    from hydra.core.global_hydra import GlobalHydra

    from heli_cli.config.hydra_private import hydra_app
    from heli_cli.launch.task import CONFIG_PATH

    GlobalHydra.instance().clear()
    try:
        loader = hydra_app(CONFIG_PATH).config_loader
    finally:
        GlobalHydra.instance().clear()
    assert isinstance(loader, ConfigLoader)
    return type(loader)


def _observe(target, calls: list, monkeypatch) -> None:
    """Record the overrides of every ``load_configuration`` call on ``target`` (a class or an instance); the call
    itself goes through unchanged."""
    original = target.load_configuration

    def load_configuration(*args, **kwargs):
        overrides = kwargs.get("overrides", args[-2] if len(args) >= 2 else None)
        calls.append((tuple(overrides), str(kwargs.get("run_mode", args[-1] if args else None))))
        return original(*args, **kwargs)

    monkeypatch.setattr(target, "load_configuration", load_configuration if isinstance(target, type) else
                        lambda *a, **k: load_configuration(*a, **k))


def test_a_batched_sweep_composes_each_set_of_group_choices_once(tmp_path, monkeypatch):
    """Two sets of group choices (controller=full, controller=pd), four jobs: the check's compositions are the only
    ones of the jobs (one each, with the launch's own override list), beside Hydra's master composition."""
    calls: list = []
    loader_class = _loader_class()
    _observe(loader_class, calls, monkeypatch)
    done = heli_main("run", "-m", "controller=full,pd", "disturbance.scale=0,1", "sim.T=0.2", "rerun.enabled=false",
                     "hydra.sweep.dir=sw", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert len(list((tmp_path / "sw").glob("*/metrics.json"))) == 4
    runs = [overrides for overrides, mode in calls if mode.endswith("RUN") and not mode.endswith("MULTIRUN")]
    for choice in ("controller=full", "controller=pd"):
        assert sum(choice in overrides for overrides in runs) == 1, runs
    assert len(runs) == 2, runs
    assert all("hydra.mode=MULTIRUN" in overrides for overrides in runs)  # composed in the launch's form
    assert sum(mode.endswith("MULTIRUN") for _, mode in calls) == 1  # Hydra's master composition, once


@pytest.fixture
def checked_then_launched(tmp_path, monkeypatch):
    """``(check, launch)``: the check of ``controller=pd sim.T=0.2`` keeping its compositions on a ``CheckedSweep``,
    then the launcher's composer of that sweep given them, its loader's compositions recorded."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode

    from heli_cli.config.compose import check_overrides
    from heli_cli.config.hydra_private import hydra_app
    from heli_cli.config.sweep_compose import SweepComposer
    from heli_cli.launch.checked_sweep import CheckedSweep
    from heli_cli.launch.task import CONFIG_PATH, MULTIRUN_MODE

    sweep_dir = f"hydra.sweep.dir={tmp_path / 'sw'}"
    (tmp_path / "cd").mkdir()
    checked = CheckedSweep()
    monkeypatch.chdir(tmp_path)

    def check(*flags: str) -> None:
        check_overrides(["-m", *flags, sweep_dir, "controller=pd", "sim.T=0.2"], launch_tail=(MULTIRUN_MODE,),
                        keep=checked.keep)

    def launch(config_dir=None):
        calls: list = []
        GlobalHydra.instance().clear()
        app = hydra_app(CONFIG_PATH, config_dir)
        loader = app.config_loader
        master = app.compose_config("config", [sweep_dir, MULTIRUN_MODE], run_mode=RunMode.MULTIRUN)
        _observe(loader, calls, monkeypatch)
        full, _ = SweepComposer(loader, master, kept=checked).sweep_config(["controller=pd", "sim.T=0.2"])
        composed = len(calls)
        want = loader.load_sweep_config(master, ["controller=pd", "sim.T=0.2"])
        assert OmegaConf.to_container(full, resolve=False) == OmegaConf.to_container(want, resolve=False)
        return composed

    try:
        yield check, launch
    finally:
        GlobalHydra.instance().clear()


def test_the_launcher_takes_the_checks_composition_when_every_input_is_the_same(checked_then_launched):
    check, launch = checked_then_launched
    check()
    assert launch() == 0  # Hydra's result, not composed again


@pytest.mark.parametrize("change", ["cwd", "config_dir"])
def test_the_launcher_composes_itself_when_an_input_of_hydras_result_changed(checked_then_launched, change,
                                                                             tmp_path, monkeypatch):
    """Another working directory (``hydra.runtime.cwd``), or another search path (the check had a
    ``--config-dir``): the launcher composes, and has Hydra's result."""
    check, launch = checked_then_launched
    check(*(["--config-dir", str(tmp_path / "cd")] if change == "config_dir" else []))
    if change == "cwd":
        (tmp_path / "elsewhere").mkdir()
        monkeypatch.chdir(tmp_path / "elsewhere")
    assert launch() == 1


def test_a_kept_composition_serves_only_the_environment_it_copied(monkeypatch):
    """Hydra copies ``hydra.job.env_copy``'s variables into the composed ``env_set``: a composition kept while one
    was unset is not handed out once it is set (nor one kept with a value once that value changed)."""
    from heli_cli.launch.checked_sweep import CheckedSweep

    monkeypatch.delenv("HELI_TEST_COPIED", raising=False)
    sweep = CheckedSweep()
    sweep.keep(("unset",), (("HELI_TEST_COPIED", None),), b"unset")
    sweep.keep(("set",), (("HELI_TEST_COPIED", "a"),), b"set")
    assert sweep.composed(("unset",)) == b"unset" and sweep.composed(("set",)) is None
    monkeypatch.setenv("HELI_TEST_COPIED", "a")
    assert sweep.composed(("unset",)) is None and sweep.composed(("set",)) == b"set"
    monkeypatch.setenv("HELI_TEST_COPIED", "b")
    assert sweep.composed(("set",)) is None and sweep.composed(("other",)) is None


def test_a_study_composes_each_set_of_group_choices_once_as_heli_run_m_does(tmp_path, monkeypatch):
    """``heli experiment`` takes ``heli run -m``'s path: each case of paper_cases is composed by the check alone."""
    calls: list = []
    _observe(_loader_class(), calls, monkeypatch)
    done = heli_main("experiment", "paper_cases", "sim.T=0.2", "rerun.enabled=false", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert len(list(tmp_path.glob("outputs/experiments/paper_cases/*/*/*/metrics.json"))) == 3
    runs = [overrides for overrides, mode in calls if mode.endswith("RUN") and not mode.endswith("MULTIRUN")]
    assert sorted(next(o for o in overrides if o.startswith("case=")) for overrides in runs) == [
        'case="1"', 'case="2"', 'case="3"'], runs
