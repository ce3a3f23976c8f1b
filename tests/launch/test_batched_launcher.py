"""The batched launcher (``hydra/launcher=batched``, heli's default for sweeps): the same job folders as the basic one.

Its two shortcuts are checked against Hydra itself: the sweep config composed once
per set of group choices (``SweepComposer``) against ``load_sweep_config``, key for
key with the ``hydra`` node; the snapshot's emitter (``config.yaml_text``) against
``OmegaConf.to_yaml``, byte for byte. Then whole sweeps: the folders of a batched
sweep against those of a basic-launcher sweep.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd
import pytest
import yaml
from omegaconf import open_dict
from typer.testing import CliRunner

from heli_cli.cli.app import app

#: Job lists that take each of the composer's paths: plain jobs sharing their base (the same choices, other values),
#: group choices, an added key and an interpolation (composed), two overrides of one key, two Hydra refuses.
COMBOS = [["controller.c1=[3,4]", "controller.rbf.seed=7", "plant.M_o=1.2"], ["controller=pd", "sim.T=2.5"],
          ["controller=pd", "sim.T=3", "saturation.enabled=false"], ["controller.rbf.seed=8", "sim.dt=0.002"],
          ["disturbance=pulse", "disturbance.scale=0.5", "initial.x1=[0.1,0.2]"],
          ['case="2"', "controller/nominal=paper", "+labels.run=a"], ["envelope=tube", "sim.T=${sim.dt}"],
          ["sensors=encoder", "sim.log_every=5", "sim.log_every=2"], ["sim.T=nope"],
          ["controller/nominal=paper", "+controller.nominal.M_o=1.1"]]


def heli(*args: str):
    return CliRunner().invoke(app, list(args))


@pytest.fixture
def sweep_loader(tmp_path):
    """(Hydra's config loader, a sweep's master config) as a launcher receives them."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode

    from heli_cli.config.hydra_private import hydra_app
    from heli_cli.config.schema import register
    from heli_cli.launch.task import CONFIG_PATH

    register()
    GlobalHydra.instance().clear()
    app_ = hydra_app(CONFIG_PATH)
    master = app_.compose_config("config", [f"hydra.sweep.dir={tmp_path / 'sw'}", "hydra.mode=MULTIRUN"],
                                 run_mode=RunMode.MULTIRUN)
    try:
        yield app_.config_loader, master
    finally:
        GlobalHydra.instance().clear()


def test_sweep_composition_equals_hydras_load_sweep_config_with_its_hydra_node(sweep_loader):
    """Job lists down each of the composer's paths (``COMBOS``), in one composer as a sweep's: ``SweepComposer.sweep_config``
    is Hydra's ``load_sweep_config``, key for key, unresolved (interpolations as written), ``hydra`` node included;
    its job config is the same without ``hydra``, and its snapshot texts are ``OmegaConf.to_yaml`` of Hydra's, byte
    for byte; a list Hydra refuses is refused with the same error type. (The value overrides alone are checked
    against ``hydra.compose`` in tests/config/test_apply.py.)"""
    from omegaconf import OmegaConf, open_dict

    from omegaconf import read_write

    from heli_cli.config.sweep_compose import SweepComposer
    from heli_cli.config.yaml_text import ConfigText
    from heli_cli.launch.batched import JOB_SUBDIR, _run_dir

    loader, master = sweep_loader
    assert OmegaConf.to_container(master.hydra.sweep, resolve=False)["subdir"] == JOB_SUBDIR  # the fast path is taken
    composer = SweepComposer(loader, master)
    plains = [0, 0]  # lists composed / given as plain containers

    def same(combo):
        try:
            expected = loader.load_sweep_config(master, list(combo))
        except Exception as exc:
            with pytest.raises(type(exc)):
                composer.sweep_config(list(combo))
            return
        full, job = composer.sweep_config(list(combo))
        want = OmegaConf.to_container(expected, resolve=False)
        assert OmegaConf.to_container(full, resolve=False) == want
        want.pop("hydra")
        assert OmegaConf.to_container(job, resolve=False) == want
        assert OmegaConf.select(full, "hydra.job.override_dirname") == expected.hydra.job.override_dirname
        assert OmegaConf.to_container(full.hydra.overrides.task, resolve=False) == list(combo) and "hydra" not in job
        # the launcher's two halves: the job config alone, and the Hydra config without a copy of the node
        assert OmegaConf.to_container(composer.job_config(list(combo)), resolve=False) == want
        plain = composer.plain_job(list(combo))  # its plain containers, where no interpolation or added key makes it compose
        assert plain is None or plain == OmegaConf.to_container(job, resolve=False, enum_to_str=True)
        plains[plain is not None] += 1
        hydras_job = OmegaConf.masked_copy(expected, [k for k in expected if k != "hydra"])
        text = ConfigText(job, fragments=composer.fragments(list(combo)) if plain is not None else None)
        assert text.as_written() == OmegaConf.to_yaml(hydras_job)  # the bytes of .hydra/config.yaml
        if plain is not None:
            assert text.plain_sorted(without={"name", "tags"}) == OmegaConf.to_yaml(
                OmegaConf.masked_copy(job, [k for k in job if k not in ("name", "tags")]), sort_keys=True)
        num = len(combo)
        hydra_cfg = composer.hydra_config(list(combo), num)
        if any("${" in line for line in combo):  # its folder name resolves in the whole config only: declined
            assert hydra_cfg is None
            return
        with open_dict(expected):
            expected.hydra.job.id = num
            expected.hydra.job.num = num
        assert list(hydra_cfg) == ["hydra"]
        assert OmegaConf.to_container(hydra_cfg, resolve=False) == {"hydra": OmegaConf.to_container(expected.hydra, resolve=False)}
        assert OmegaConf.select(hydra_cfg, "hydra.sweep.subdir") == OmegaConf.select(expected, "hydra.sweep.subdir")
        folder = Path(str(OmegaConf.select(expected, "hydra.sweep.dir"))) / str(OmegaConf.select(expected, "hydra.sweep.subdir"))
        assert _run_dir(hydra_cfg) == str(folder.absolute())
        with read_write(hydra_cfg.hydra.runtime), open_dict(expected):  # as run_job sets it, then the snapshot
            hydra_cfg.hydra.runtime.output_dir = expected.hydra.runtime.output_dir = str(folder)
        assert composer.hydra_yaml(list(combo))(hydra_cfg) == OmegaConf.to_yaml(OmegaConf.masked_copy(expected, "hydra"))

    for combo in COMBOS:
        same(combo)
    assert plains == [3, 5]  # the added key, the interpolation and the two overrides of one key composed


def test_a_hydra_node_that_reads_job_keys_takes_hydras_own_composition(tmp_path):
    """A sweep folder named after a job key (``${name}``) resolves only in the whole sweep config: there
    ``hydra_config`` declines and the launcher composes the job as Hydra does (``sweep_config``)."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.types import RunMode
    from omegaconf import OmegaConf

    from heli_cli.config.hydra_private import hydra_app
    from heli_cli.config.sweep_compose import SweepComposer
    from heli_cli.config.schema import register
    from heli_cli.launch.task import CONFIG_PATH

    register()
    GlobalHydra.instance().clear()
    try:
        app_ = hydra_app(CONFIG_PATH)
        master = app_.compose_config("config", [f"hydra.sweep.dir={tmp_path}", "hydra.mode=MULTIRUN",
                                                "hydra.sweep.subdir=${name}_${hydra.job.num}"], run_mode=RunMode.MULTIRUN)
        composer = SweepComposer(app_.config_loader, master)
        assert composer.hydra_config(["name=a"], 0) is None
        full, _ = composer.sweep_config(["name=a"])
        with open_dict(full):
            full.hydra.job.num = 0
        assert OmegaConf.select(full, "hydra.sweep.subdir") == "a_0"
    finally:
        GlobalHydra.instance().clear()


def test_the_snapshot_emitter_writes_omegaconfs_text(sweep_loader):
    """``yaml_text.to_yaml`` against ``OmegaConf.to_yaml`` on sweep configs with strings that need quoting,
    long lines, unicode, special floats, sorted and resolved (the config hash's form)."""
    from omegaconf import OmegaConf, open_dict

    from heli_cli.config.sweep_compose import SweepComposer
    from heli_cli.config.yaml_text import to_yaml

    loader, master = sweep_loader
    composer = SweepComposer(loader, master)
    for combo in (["controller=pd", 'case="2"'], ["envelope=tube", "envelope.tau=inf", "plant=quanser"], []):
        full, job = composer.sweep_config(combo)
        with open_dict(job):
            job.extra = {"quoted": ["true", "1", "1.5e3", "null", "~", "yes", ""], "long": "x=" + "ab," * 60,
                         "unicode": "τ ∞ é", "nan": float("nan"), "neg_inf": float("-inf"), "colon": "a: b", "hash": "# c"}
        for node in (full.hydra, job, full.hydra.overrides.task):
            assert to_yaml(node) == OmegaConf.to_yaml(node)
        assert to_yaml(job, resolve=True, sort_keys=True) == OmegaConf.to_yaml(job, resolve=True, sort_keys=True)


def _jobs(sweep: Path) -> list[Path]:
    return sorted((p for p in sweep.iterdir() if p.is_dir() and not p.name.startswith(".")), key=lambda p: int(p.name.split("_")[0]))


def _hydra_yaml(job: Path) -> dict:
    """The job's hydra.yaml without what differs between two sweeps by design: their folders and launcher."""
    node = yaml.safe_load((job / ".hydra" / "hydra.yaml").read_text())["hydra"]
    for key in ("launcher", "sweeper", "sweep"):
        node.pop(key)
    node["runtime"].pop("output_dir")
    for key in ("hydra/launcher", "hydra/sweeper"):
        node["runtime"]["choices"].pop(key)
    node["overrides"]["hydra"] = [o for o in node["overrides"]["hydra"] if not o.startswith(("hydra.sweep.dir=", "hydra/launcher="))]
    return node


def test_a_batched_sweep_writes_the_folders_of_a_basic_sweep(in_tmp):
    """Kernel jobs (the adaptive controller) and jobs the kernel cannot take (PD on the numpy RK4, solve_ivp)
    in one sweep, with recordings: every job folder holds the same files as the basic launcher's, the same
    config.yaml and overrides.yaml bytes, the same hydra.yaml but for folders and launcher, the same
    statuses and metrics (to 1e-12) and the same time series."""
    args = ["-m", "controller=full,pd", "sim=rk4,ivp", "sim.T=0.3", "output.summary=false"]
    assert heli("run", *args, "hydra.sweep.dir=batched").exit_code == 0
    assert heli("run", *args, "hydra.sweep.dir=basic", "hydra/launcher=basic").exit_code == 0
    batched, basic = _jobs(in_tmp / "batched"), _jobs(in_tmp / "basic")
    assert [j.name for j in batched] == [j.name for j in basic] and len(batched) == 4
    assert "BatchedLauncher" in (batched[0] / ".hydra" / "hydra.yaml").read_text()
    for a, b in zip(batched, basic):
        assert sorted(p.relative_to(a).as_posix() for p in a.rglob("*")) == sorted(p.relative_to(b).as_posix() for p in b.rglob("*"))
        for name in ("config.yaml", "overrides.yaml"):
            assert (a / ".hydra" / name).read_bytes() == (b / ".hydra" / name).read_bytes(), (a.name, name)
        assert _hydra_yaml(a) == _hydra_yaml(b)
        ma, mb = (json.loads((j / "metrics.json").read_text()) for j in (a, b))
        assert ma["status"] == mb["status"] == "ok" and ma["overrides"] == mb["overrides"]
        source = ("git_commit", "git_dirty")  # the checkout's state when each sweep ran, not the launcher's doing
        assert all(key in ma["provenance"] and key in mb["provenance"] for key in source)
        assert {k: v for k, v in ma["provenance"].items() if k not in source} == \
            {k: v for k, v in mb["provenance"].items() if k not in source}
        assert ma.get("warnings") == mb.get("warnings")
        assert ma["metrics"].keys() == mb["metrics"].keys()
        for key, value in mb["metrics"].items():
            assert ma["metrics"][key] == (pytest.approx(value, rel=0, abs=1e-12) if isinstance(value, float) else value), key
        pd.testing.assert_frame_equal(pd.read_parquet(a / "timeseries.parquet"), pd.read_parquet(b / "timeseries.parquet"),
                                      check_exact=False, rtol=0, atol=1e-12)
    ta, tb = (pd.read_parquet(in_tmp / s / "metrics.parquet") for s in ("batched", "basic"))
    assert list(ta["status"]) == list(tb["status"]) and list(ta["job"]) == list(tb["job"])


def test_a_job_whose_plan_fails_is_its_own_error(in_tmp, monkeypatch):
    """A job whose plan does not build when it runs (a test hook: the sweep check passed it) is that job's
    error, with the message any launcher records; the kernel jobs around it are ok."""
    import heli_cli.config.plan as plan
    import heli_cli.launch.job as job

    real = plan.build_plan

    def build_plan(cfg, *args, **kwargs):
        if cfg.controller.rbf.seed == 1:
            raise plan.ConfigError("controller.rbf.seed", "planned failure (test hook)")
        return real(cfg, *args, **kwargs)

    monkeypatch.setattr(plan, "build_plan", build_plan)
    monkeypatch.setattr(job, "build_plan", build_plan)
    result = heli("run", "-m", "controller.rbf.seed=0,1,2", "sim.T=0.2", "output.summary=false", "hydra.sweep.dir=sw")
    assert result.exit_code == 1
    table = pd.read_parquet(in_tmp / "sw" / "metrics.parquet")
    assert list(table["status"]) == ["ok", "error", "ok"], result.output
    assert table.loc[1, "error"] == "ConfigError: controller.rbf.seed: planned failure (test hook)"


def test_a_study_runs_on_its_own_path(in_tmp):
    assert heli("run", "-m", "mc=robust", "mc.n=3", "controller.rbf.seed=0,1", "sim.T=0.2", "rerun.enabled=false",
                "output.summary=false", "hydra.sweep.dir=mc").exit_code == 0
    assert all((j / "mc_metrics.parquet").is_file() for j in _jobs(in_tmp / "mc"))


def test_the_window_bounds_the_jobs_in_flight(in_tmp, monkeypatch):
    """With ``hydra.launcher.window=2`` at most 2 * 2 jobs are prepared (plan built, simulation queued) ahead of
    the one being written, and the folders are written in job order."""
    import heli_cli.config.plan as plan
    import heli_cli.launch.batched as batched

    built, written, ahead = [0], [], []
    real_build, real_run = plan.build_plan, batched._run_job

    def build_plan(cfg, *args, **kwargs):
        built[0] += 1
        return real_build(cfg, *args, **kwargs)

    def run_job(hydra_context, task_function, config, *args, **kwargs):
        ahead.append(built[0] - len(written) - 1)
        written.append(config.hydra.job.num)
        return real_run(hydra_context, task_function, config, *args, **kwargs)

    monkeypatch.setattr(plan, "build_plan", build_plan)
    monkeypatch.setattr(batched, "_run_job", run_job)
    result = heli("run", "-m", "controller.rbf.seed=range(0,10)", "sim.T=0.05", "rerun.enabled=false", "output.summary=false",
                  "hydra.launcher.window=2", "hydra.sweep.dir=sw")
    assert result.exit_code == 0, result.output
    assert written == list(range(10)) and max(ahead) == 4 and built[0] == 10


@pytest.mark.slow  # a sweep's memory
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self")
def test_a_batched_sweep_keeps_nothing_per_job(tmp_path, monkeypatch):
    """Python heap kept between job 8 and job 24 of a batched sweep (window 2), by tracemalloc (cf. the
    basic launcher's test in test_sweep_memory.py)."""
    from heap_per_job import sweep_heap_per_job

    code, traced = sweep_heap_per_job(monkeypatch, 6, [
        "-m", "controller.rbf.seed=range(0,24)", "sim.T=0.05", "rerun.enabled=false", "output.summary=false",
        "hydra.launcher.window=2", f"hydra.sweep.dir={tmp_path / 'sweep'}"])
    assert code == 0 and len(traced) == 24
    grown = (traced[24] - traced[8]) / 2**20
    assert grown < 0.5, f"{grown:.2f} MB kept by 16 jobs"


def test_the_sweep_writes_its_comparison_from_the_batch_up_to_the_limit(in_tmp, monkeypatch):
    """Recordings on: comparison.rrd appears in the sweep folder, overlaying each run's series as its Parquet
    holds them (heli view then opens it as it is); above COMPARISON_MAX_RUNS jobs, or without recordings, it
    is left to heli view."""
    import numpy as np

    import heli_cli.launch.batched as batched
    from heli_cli.cli.view import collect_recordings, comparison_for
    from tests.sinks.test_rerun_sink import read_back, series

    assert heli("run", "-m", "controller=full,pd", "sim.T=0.2", "output.summary=false", "hydra.sweep.dir=sw").exit_code == 0
    target = in_tmp / "sw" / "comparison.rrd"
    made = target.stat().st_mtime_ns
    assert comparison_for(collect_recordings([in_tmp / "sw"]), [in_tmp / "sw"]) == target and target.stat().st_mtime_ns == made
    timed, _ = read_back(target)
    for k, job in enumerate(_jobs(in_tmp / "sw")):
        frame = pd.read_parquet(job / "timeseries.parquet")
        np.testing.assert_array_equal(series(timed, f"/compare/error/yaw/run{k}"), frame["z1_2"].to_numpy())
    assert heli("run", "-m", "controller=full,pd", "sim.T=0.2", "output.summary=false", "rerun.enabled=false",
                "hydra.sweep.dir=off").exit_code == 0
    monkeypatch.setattr(batched, "COMPARISON_MAX_RUNS", 1)
    assert heli("run", "-m", "controller=full,pd", "sim.T=0.2", "output.summary=false", "hydra.sweep.dir=big").exit_code == 0
    assert not (in_tmp / "off" / "comparison.rrd").exists() and not (in_tmp / "big" / "comparison.rrd").exists()


@pytest.mark.slow
@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_an_interrupted_batched_sweep_resumes_to_the_uninterrupted_table(tmp_path, sig):
    """Kernel jobs, stopped once job 0 is written: finished jobs are ok, at most the one being written is
    interrupted, jobs simulated ahead but not written have no folder; resume gives the table of a sweep
    that was never stopped."""
    import signal
    import subprocess

    from test_interrupt import heli as heli_process
    from test_interrupt import metric_columns, wait_for

    args = ["-m", "controller.rbf.seed=range(0,24)", "sim.T=10", "output.summary=false", "rerun.enabled=false"]
    sweep = tmp_path / "sweep"
    proc = subprocess.Popen([sys.executable, "-m", "heli_cli", "run", *args, f"hydra.sweep.dir={sweep}"], cwd=tmp_path,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for(lambda: list(sweep.glob("0_*/metrics.json")), proc)
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "Traceback" not in err, err
    statuses = {int(p.parent.name.split("_")[0]): json.loads(p.read_text())["status"] for p in sweep.glob("*/metrics.json")}
    done = sorted(k for k, s in statuses.items() if s == "ok")
    assert done == list(range(len(done))) and 1 <= len(done) < 24  # in job order, and not all
    assert set(statuses.values()) <= {"ok", "interrupted"} and list(statuses.values()).count("interrupted") <= 1
    assert heli_process(tmp_path, "--resume", str(sweep)).returncode == 0
    assert heli_process(tmp_path, *args, f"hydra.sweep.dir={tmp_path / 'fresh'}").returncode == 0
    a, b = (metric_columns(pd.read_parquet(s / "metrics.parquet")) for s in (sweep, tmp_path / "fresh"))
    assert list(a["status"]) == ["ok"] * 24
    pd.testing.assert_frame_equal(a, b)


def test_plain_jobs_decline_what_only_a_composition_gives_and_raise_hydras_error(sweep_loader):
    """Two overrides of one key (or of a key inside another), an added key, an interpolation: composed
    instead (None); an override Hydra refuses raises Hydra's own error, every time it is asked for."""
    from heli_cli.config.sweep_compose import SweepComposer

    loader, master = sweep_loader
    composer = SweepComposer(loader, master)
    for combo in (["controller.c1=[3,4]", "controller.c1=[5,6]"], ["controller.rbf.seed=1", "controller.rbf={seed: 2}"],
                  ["+controller.nominal.M_o=1.1"], ["sim.T=${sim.dt}"]):
        assert composer.plain_job(combo) is None, combo
    for _ in range(2):
        with pytest.raises(Exception) as hydra_error:
            loader.load_sweep_config(master, ["sim.T=nope"])
        with pytest.raises(type(hydra_error.value)):
            composer.plain_job(["sim.T=nope"])


def test_plain_jobs_applied_to_one_copy_of_the_base_equal_each_jobs_own_composition_job_after_job(sweep_loader):
    """The overrides that assign share one copy of the base (``PlainJobs._scratch``): a job after others that set
    the same key, another key or a mapping (merged, on a fresh copy), and after an override Hydra refused, is
    still the job's own composition (its overrides applied to a fresh copy of its base, ``job_config``), key for key."""
    from omegaconf import OmegaConf

    from heli_cli.config.sweep_compose import SweepComposer

    loader, master = sweep_loader
    composer = SweepComposer(loader, master)

    def hydras(combo):
        return OmegaConf.to_container(composer.job_config(combo), resolve=False, enum_to_str=True)

    jobs = [["controller.rbf.seed=1", "sim.T=2"], ["controller.rbf.seed=2", "sim.T=3"], ["controller.c1=[3,4]"],
            ["controller.c1=[5,6]", "controller.rbf.seed=1"], ["controller.rbf.seed=3"], ["controller.rbf={width: 2.0}"],
            ["controller.rbf={seed: 5}"], ["plant.M_o=1.2"], ["sim.T=nope"], ["sim.T=4"], ["controller.rbf.seed=1", "sim.T=2"]]
    for combo in jobs:
        if combo == ["sim.T=nope"]:
            with pytest.raises(Exception):
                composer.plain_job(combo)
            continue
        plain = composer.plain_job(combo)
        assert plain is not None and plain == hydras(combo), combo
