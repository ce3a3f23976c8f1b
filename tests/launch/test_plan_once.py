"""A sweep on the batched launcher builds each job's experiment once (in its check, which hands it to the
launcher: ``launch.checked_sweep.CheckedPlan``), and each job gets its own Hydra config, written by no other job."""

from __future__ import annotations

import json

import pytest

from tests.launch.test_batched_launcher import sweep_loader  # noqa: F401  (a fixture)

SHORT = ("sim.T=0.05", "rerun.enabled=false", "output.summary=false")


@pytest.fixture
def builds(monkeypatch):
    """The overrides' experiments built (``config.plan.build_experiment``, which the check and the launcher call)."""
    import heli_cli.config.plan as plan

    built: list[int] = [0]
    real = plan.build_experiment

    def counted(*args, **kwargs):
        built[0] += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(plan, "build_experiment", counted)
    return built


def _statuses(folder):
    return sorted(json.loads((job / "metrics.json").read_text())["status"] for job in folder.iterdir() if job.is_dir())


def test_past_the_kept_plans_the_launcher_builds_the_rest(in_tmp, builds, monkeypatch):
    """The check keeps ``KEPT_PLANS`` jobs' experiments at most (memory stays flat in a sweep's length): the later
    jobs are built by the launcher again, with the same results."""
    import heli_cli.launch.checked_sweep as checked_sweep
    from in_process import heli_main

    monkeypatch.setattr(checked_sweep, "KEPT_PLANS", 2)
    done = heli_main("run", "-m", "controller.rbf.seed=0,1,2,3", *SHORT, "hydra.sweep.dir=sw", cwd=in_tmp)
    assert done.returncode == 0, done.stderr
    assert _statuses(in_tmp / "sw") == ["ok"] * 4
    assert builds[0] == 4 + 2


def test_each_job_gets_its_own_hydra_config(sweep_loader):  # noqa: F811
    """Two jobs of one set of group choices: the second's Hydra config leaves the first's as it was."""
    from omegaconf import OmegaConf

    from heli_cli.config.sweep_compose import SweepComposer

    composer = SweepComposer(*sweep_loader)
    first = composer.hydra_config(["controller.rbf.seed=1"], 0, "/sweep/0_seed1")
    before = OmegaConf.to_container(first, resolve=False)
    second = composer.hydra_config(["controller.rbf.seed=2"], 1, "/sweep/1_seed2")
    assert OmegaConf.to_container(first, resolve=False) == before
    assert (list(first.hydra.overrides.task), first.hydra.job.num, first.hydra.runtime.output_dir) == (
        ["controller.rbf.seed=1"], 0, "/sweep/0_seed1")
    assert (list(second.hydra.overrides.task), second.hydra.job.num, second.hydra.runtime.output_dir) == (
        ["controller.rbf.seed=2"], 1, "/sweep/1_seed2")
    assert OmegaConf.is_readonly(first.hydra) and OmegaConf.is_readonly(second.hydra)


def test_a_signal_while_a_jobs_hydra_config_is_made_leaves_the_others_whole(sweep_loader, monkeypatch):  # noqa: F811
    """Ctrl-C in the middle of making a job's Hydra config: the interrupt itself comes out, and the configs of the
    jobs before and after it are theirs alone."""
    from omegaconf import OmegaConf

    import heli_cli.config.apply as apply
    from heli_cli.config.sweep_compose import SweepComposer

    composer = SweepComposer(*sweep_loader)
    first = composer.hydra_config(["controller.rbf.seed=1"], 0)
    before = OmegaConf.to_container(first, resolve=False)
    real = apply.override_dirname

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(apply, "override_dirname", interrupted)  # after the job's overrides.task is written
    with pytest.raises(KeyboardInterrupt):
        composer.hydra_config(["controller.rbf.seed=2"], 1)
    monkeypatch.setattr(apply, "override_dirname", real)
    assert OmegaConf.to_container(first, resolve=False) == before
    third = composer.hydra_config(["controller.rbf.seed=3"], 2)
    assert list(third.hydra.overrides.task) == ["controller.rbf.seed=3"] and third.hydra.job.num == 2
    assert third.hydra.job.override_dirname == "controller.rbf.seed=3"


def test_the_check_keeps_plans_for_the_batched_launcher_only_and_at_most_kept():
    from heli_cli.launch.checked_sweep import CheckedSweep
    from tests.launch.test_sim_workers import _Job

    ahead = CheckedSweep(None, kept=2)
    for seed in range(3):
        ahead.checked(_Job([f"a={seed}"], {"a": seed}))
    ahead.checked(_Job(["b=1"], {"b": 1}, launcher="hydra._internal.core_plugins.basic_launcher.BasicLauncher"))
    assert [ahead.has([f"a={seed}"]) for seed in range(3)] == [True, True, False] and not ahead.has(["b=1"])
    kept = ahead.take(["a=0"], {"a": 0})
    assert kept is not None and kept.future is None and kept.built == (kept.experiment, None)
    assert ahead.take(["a=1"], {"a": 1.5}) is None and not ahead.has(["a=1"])  # another config: built again


def _folder_bytes(sweep) -> dict:
    """Each job's files as the run wrote them: metrics.json without its run folder and wall time, the rest as bytes
    (hydra.yaml with the sweep's folder written as SWEEP)."""
    out = {}
    for job in sorted(p for p in sweep.iterdir() if p.is_dir()):
        for path in sorted(p for p in job.rglob("*") if p.is_file()):
            name = f"{job.name}/{path.relative_to(job)}"
            if path.name == "metrics.json":
                metrics = json.loads(path.read_text())
                metrics.pop("run_dir"), metrics.pop("wall_time_s")
                out[name] = metrics
            elif path.name != "status.json":
                out[name] = path.read_bytes().replace(str(sweep).encode(), b"SWEEP")
    return out


def test_a_sweep_builds_each_jobs_experiment_once_and_writes_what_the_launchers_own_build_writes(in_tmp, builds,
                                                                                                 monkeypatch):
    """Four jobs over two sets of group choices (the first job of each composed, the others plain): four builds; the
    same sweep with no experiment kept by the check (each built twice): the same metrics (config hashes too), time
    series and ``.hydra/`` bytes."""
    import heli_cli.launch.checked_sweep as checked_sweep
    from in_process import heli_main

    sweep = ("disturbance=paper,none", "controller.rbf.seed=0,1", *SHORT)
    assert heli_main("run", "-m", *sweep, f"hydra.sweep.dir={in_tmp / 'kept'}", cwd=in_tmp).returncode == 0
    assert builds[0] == 4
    monkeypatch.setattr(checked_sweep, "KEPT_PLANS", 0)
    assert heli_main("run", "-m", *sweep, f"hydra.sweep.dir={in_tmp / 'built'}", cwd=in_tmp).returncode == 0
    assert builds[0] == 4 + 8
    kept, built = _folder_bytes(in_tmp / "kept"), _folder_bytes(in_tmp / "built")
    assert [v["status"] for k, v in kept.items() if k.endswith("metrics.json")] == ["ok"] * 4
    assert len([k for k in kept if k.endswith("timeseries.parquet")]) == 4
    assert kept == built
