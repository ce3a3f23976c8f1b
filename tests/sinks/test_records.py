"""Trustworthy records (issue 11): heli never deletes or changes what it did not make, never
calls a failed run ok, never runs code named in an override, and checks every sweep job up front.

Each test reproduces one defect of the issue; each bad input must end in one line on stderr,
exit code 2 and nothing written.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from file_limits import limit_file_size

from heli_cli.cli.app import app
from heli_cli.config.build import ConfigError
from heli_cli.config.compose import check_overrides
from heli_cli.overrides import quote_case

QUIET = ["output.summary=false", "rerun.enabled=false"]


def heli(*args: str):
    return CliRunner().invoke(app, list(args))


def snapshot(root: Path) -> dict[str, tuple[int, int, bytes | None]]:
    """Every path below ``root`` with its mode, mtime and (for files) content."""
    out = {}
    for path in sorted(root.rglob("*")):
        st = path.lstat()
        out[str(path.relative_to(root))] = (st.st_mode, st.st_mtime_ns, path.read_bytes() if path.is_file() else None)
    return out


def assert_one_line_exit_2(result, *words: str) -> None:
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith("heli: error: ") and result.stderr.count("\n") == 1, result.stderr
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.stderr, result.stderr


# 1. data loss -------------------------------------------------------------------------------

@pytest.mark.parametrize("extra", [["sim.T=-1"], ["controller.c1=[nan,1]"], ["sim.T=0.05"]])
def test_a_folder_that_existed_is_never_removed_or_changed(in_tmp, extra):
    folder = in_tmp / "P"
    folder.mkdir()
    (folder / "thesis.tex").write_text("x")
    before = snapshot(in_tmp)
    result = heli("run", "hydra.run.dir=P", *extra, *QUIET)
    assert_one_line_exit_2(result)
    assert snapshot(in_tmp) == before


def test_the_working_directory_is_never_removed(in_tmp):
    (in_tmp / "notes.txt").write_text("keep")
    before = snapshot(in_tmp)
    for extra in (["controller.c1=[nan,1]"], ["sim.T=0.05"]):
        assert_one_line_exit_2(heli("run", "hydra.run.dir=.", *extra, *QUIET))
    assert in_tmp.is_dir() and snapshot(in_tmp) == before


def test_an_empty_folder_the_user_made_is_used_and_kept(in_tmp):
    (in_tmp / "E").mkdir()
    assert_one_line_exit_2(heli("run", "hydra.run.dir=E", "sim.T=-1", *QUIET))
    assert (in_tmp / "E").is_dir() and not any((in_tmp / "E").iterdir())
    result = heli("run", "hydra.run.dir=E", "sim.T=0.05", *QUIET)
    assert result.exit_code == 0, result.output
    assert json.loads((in_tmp / "E" / "metrics.json").read_text())["status"] == "ok"


def test_a_refused_run_leaves_no_folder_behind(in_tmp):
    assert_one_line_exit_2(heli("run", "hydra.run.dir=new/deep/run", "sim.T=-1", *QUIET), "sim.T")
    assert not (in_tmp / "new").exists()


# 2. a failed run is never ok -----------------------------------------------------------------

@pytest.mark.parametrize("node", ["rerun", "output", "controller", "sim", "initial", "envelope"])
def test_deleting_a_node_is_bad_input(in_tmp, node):
    result = heli("run", f"~{node}", "sim.T=0.3", *QUIET[:1])
    assert_one_line_exit_2(result, f"{node}: cannot be deleted")
    result = heli("run", "-m", "case=1,2", "sim.T=0.1", f"~{node}")
    assert_one_line_exit_2(result, f"{node}: cannot be deleted")
    assert not (in_tmp / "outputs").exists()


def test_a_failure_while_writing_the_time_series_makes_the_run_error(in_tmp, monkeypatch):
    import heli_cli.sinks.run_folder

    def full_disk(target, frame, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(heli_cli.sinks.run_folder, "write_parquet", full_disk)
    result = heli("run", "sim.T=0.05", *QUIET)
    assert result.exit_code == 1 and "No space left on device" in result.stderr, result.output
    (metrics,) = in_tmp.glob("outputs/runs/*/*/metrics.json")
    payload = json.loads(metrics.read_text())
    assert payload["status"] == "error" and "No space left" in payload["error"]
    assert not (metrics.parent / "timeseries.parquet").exists()


def test_a_full_disk_in_a_real_process_gives_status_error_and_no_temp_files(tmp_path):
    """RLIMIT_FSIZE stands in for a full disk: metrics.json (small) fits, the time series does not."""
    run = subprocess.run([sys.executable, "-m", "heli_cli", "run", "sim.T=2", "hydra.run.dir=r", *QUIET],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300, preexec_fn=limit_file_size(40_000))
    assert run.returncode == 1, run.stderr
    assert "Traceback" not in run.stderr and run.stderr.count("\n") == 1
    payload = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert payload["status"] == "error"
    assert not (tmp_path / "r" / "timeseries.parquet").exists()
    assert not list((tmp_path / "r").glob(".*.tmp"))


# 5. no code from an override -----------------------------------------------------------------

CALLBACK = ["+hydra.callbacks.x._target_=builtins.open", "+hydra.callbacks.x.file=v.txt", "+hydra.callbacks.x.mode=w"]


@pytest.mark.parametrize("args", [
    CALLBACK,
    ["hydra.callbacks.sweep_table._target_=builtins.print"],
    ["+hydra.job_logging.handlers.x.class=mymodule.Handler"],
    ["hydra.hydra_logging.root.level=DEBUG"],
    ["hydra/job_logging=evil"],
    ["hydra.searchpath=[file:///tmp]"],
    ["hydra.output_subdir=null"],
    ["hydra.mode=MULTIRUN"],
    ["hydra.launcher._target_=os.system"],
    ["hydra.launcher.setup=[touch pwned]"],
    ["+controller.x={_target_: os.system}"],
    ["+_target_=subprocess.run"],
])
def test_overrides_that_could_run_code_are_refused(in_tmp, args):
    (in_tmp / "v.txt").write_text("precious")
    for mode in ([], ["-m", "case=1,2"]):
        assert_one_line_exit_2(heli("run", *mode, *args, "sim.T=0.05", *QUIET))
    assert (in_tmp / "v.txt").read_text() == "precious"
    assert not (in_tmp / "outputs").exists() and not (in_tmp / "pwned").exists()


def test_a_study_file_cannot_run_code_or_choose_its_folder(in_tmp):
    (in_tmp / "v.txt").write_text("precious")
    (in_tmp / "experiments").mkdir()
    lines = {"evil": CALLBACK, "away": [f"hydra.sweep.dir={in_tmp / 'elsewhere'}"], "sub": ["hydra.sweep.subdir=x"]}
    for name, bad in lines.items():
        text = "overrides:\n  - case=1,2\n" + "".join(f"  - '{b}'\n" for b in bad)
        (in_tmp / "experiments" / f"{name}.yaml").write_text(text)
        assert_one_line_exit_2(heli("experiment", name), "overrides: hydra.")
    assert (in_tmp / "v.txt").read_text() == "precious"
    assert not (in_tmp / "outputs").exists() and not (in_tmp / "elsewhere").exists()


def test_a_config_dir_cannot_bring_a_callback_or_a_logging_factory(in_tmp):
    (in_tmp / "v.txt").write_text("precious")
    cases = in_tmp / "mine" / "case"
    cases.mkdir(parents=True)
    (cases / "evil.yaml").write_text("# @package _global_\nhydra:\n  callbacks:\n    x:\n      _target_: builtins.open\n"
                                     "      file: v.txt\n      mode: w\n")
    (cases / "log.yaml").write_text("# @package _global_\nhydra:\n  job_logging:\n    handlers:\n      x:\n"
                                    "        (): builtins.open\n")
    for case in ("evil", "log"):
        for mode in ([], ["-m"]):
            result = heli("run", *mode, "--config-dir", str(in_tmp / "mine"), f"case={case}", "sim.T=0.05", *QUIET)
            assert_one_line_exit_2(result, "hydra.")
    assert (in_tmp / "v.txt").read_text() == "precious" and not (in_tmp / "outputs").exists()


# 6. the sweep sub-folder ---------------------------------------------------------------------

@pytest.mark.parametrize("subdir", ["same", "../${hydra.job.num}", "${hydra.job.num}/../../x", "/tmp/${hydra.job.num}",
                                    "${hydra.job.num}_${oc.env:HOME}", "${hydra.job.override_dirname}"])
def test_a_sweep_subdir_must_be_unique_and_inside(in_tmp, subdir):
    assert_one_line_exit_2(heli("run", "-m", "case=1,2", "sim.T=0.05", f"hydra.sweep.subdir={subdir}", *QUIET),
                           "hydra.sweep.subdir")
    assert not (in_tmp / "outputs").exists()


def test_a_sweep_subdir_with_the_job_number_works(in_tmp):
    result = heli("run", "-m", "disturbance.scale=0.5,1", "sim.T=0.05", "hydra.sweep.dir=sw", "hydra.sweep.subdir=job${hydra.job.num}", *QUIET)
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (in_tmp / "sw").glob("job*")) == ["job0", "job1"]


# 7. reusing a folder -------------------------------------------------------------------------

def test_a_sweep_into_a_used_folder_is_refused_and_resume_is_named(in_tmp):
    assert heli("run", "-m", "disturbance.scale=0.5,1", "sim.T=0.05", "hydra.sweep.dir=sw", *QUIET).exit_code == 0
    before = snapshot(in_tmp / "sw")
    result = heli("run", "-m", "case=1,2,3", "sim.T=0.05", "hydra.sweep.dir=sw", *QUIET)
    assert_one_line_exit_2(result, "is not empty", "heli run --resume")
    assert snapshot(in_tmp / "sw") == before


def test_a_run_into_a_used_run_folder_is_refused(in_tmp):
    assert heli("run", "sim.T=0.05", "hydra.run.dir=r", "rerun.enabled=true", *QUIET[:1]).exit_code == 0
    before = snapshot(in_tmp / "r")
    assert_one_line_exit_2(heli("run", "sim.T=0.1", "hydra.run.dir=r", *QUIET), "is not empty")
    assert snapshot(in_tmp / "r") == before


def test_a_folder_held_by_another_process_is_refused_at_once(in_tmp):
    from heli_cli.sinks.folders import claim

    holder = claim(in_tmp / "busy", "test")
    try:
        for mode in (["-m", "case=1,2", "hydra.sweep.dir=busy"], ["hydra.run.dir=busy"]):
            assert_one_line_exit_2(heli("run", *mode, "sim.T=0.05", *QUIET), "another heli process")
    finally:
        holder.release()
    assert not any((in_tmp / "busy").iterdir())


def test_two_concurrent_sweeps_into_one_folder_never_interleave(tmp_path):
    """Two processes race for one sweep folder: exactly one runs it, the other is refused with exit 2."""
    cmd = [sys.executable, "-m", "heli_cli", "run", "-m", "case=1,2", "sim.T=0.05", "hydra.sweep.dir=sw", *QUIET]
    procs = [subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    jobs = sorted(p.name for p in (tmp_path / "sw").iterdir() if p.is_dir() and not p.name.startswith("."))
    assert [j.split("_", 1)[0] for j in jobs] == ["0", "1"]


# 10, 11. one line for every bad value --------------------------------------------------------

BAD = [
    (["controller.rbf.seed=-5"], "controller.rbf.seed"),
    (["disturbance=noise", "disturbance.seed=-1"], "disturbance.seed"),
    (["mc=robust", "mc.n=2", "mc.seed=-1"], "mc.seed"),
    (["sim.T=${oc.env:HOME}"], "sim.T"),
    (["sim.T=${sim.T}"], "sim.T"),
    (["controller.Gamma1=inf"], "controller.Gamma1"),
    (["controller.d0=inf"], "controller.d0"),
    (["controller.rbf.width=inf"], "controller.rbf.width"),
    (["initial.W=nan"], "initial.W"),
    (["initial.Dhat=inf"], "initial.Dhat"),
    (["sim=ivp", "sim.rtol=inf"], "sim.rtol"),
    (["sim=ivp", "sim.atol=nan"], "sim.atol"),
    (["sim.divergence_threshold=inf"], "sim.divergence_threshold"),
    (["metrics.settle_window=inf"], "metrics.settle_window"),
    (["plant.M_o=-inf"], "plant.M_o"),
    (["disturbance.scale=nan"], "disturbance.scale"),
    (["reference=smooth_step", "reference.t0=inf"], "reference.t0"),
]


@pytest.mark.parametrize("args,key", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_values_name_their_key(args, key):
    with pytest.raises(ConfigError) as info:
        check_overrides(quote_case(args))
    assert str(info.value).startswith(f"{key}: ") and "\n" not in str(info.value), str(info.value)


@pytest.mark.parametrize("args", [["~controller"], ["~initial"], ["sim.T=${oc.env:HOME}"], ["controller.rbf.seed=-5"],
                                  ["mc=robust", "mc.seed=-1"]])
def test_bad_values_give_one_line_and_no_folder(in_tmp, args):
    assert_one_line_exit_2(heli("run", *args, *QUIET))
    assert not (in_tmp / "outputs").exists()


def test_a_tube_may_keep_its_width_forever(in_tmp):
    result = heli("run", "envelope=tube", "envelope.tau=inf", "sim.T=0.05", *QUIET)
    assert result.exit_code == 0, result.output


# 12. every combination of a large sweep is checked --------------------------------------------

def test_a_bad_combination_deep_in_a_large_sweep_is_found():
    """low=[5,5] is fine with high=[24,24] and high=[1,1] with low=[-24,-24]; only the pair fails.
    A check that varies one key at a time around the first job (what large sweeps had) misses it."""
    args = ["-m", "saturation.low=[-24,-24],[5,5]", "saturation.high=[24,24],[1,1]", "controller.rbf.seed=range(0,100)",
            "sim.T=1"]
    with pytest.raises(ConfigError) as info:
        check_overrides(args)
    assert str(info.value).startswith("saturation.low: must be < saturation.high")


@pytest.mark.slow  # random lists against Hydra's own composition; tests/config/test_apply.py has the fixed ones
def test_fast_composition_equals_hydras_for_random_override_lists():
    """The sweep check composes once per set of group choices and applies values to a copy; the result
    must be Hydra's own composition, key for key (unresolved, so interpolations are compared as written)."""
    import hypothesis.strategies as st
    from hydra import compose, initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hypothesis import given, settings
    from omegaconf import OmegaConf

    from heli_cli.config.compose import _Composer
    from heli_cli.config.schema import register

    groups = {"case": ['"1"', '"2"', '"3"'], "controller": ["full", "no_blf", "no_sat_comp", "pd", "lqr"],
              "reference": ["paper", "constant", "smooth_step", "multisine"], "envelope": ["paper", "constant", "tube"],
              "disturbance": ["paper", "none", "pulse", "noise", "paper_plus_pulse"], "sim": ["rk4", "ivp"],
              "mc": ["none", "robust"], "scenario": ["paper", "stress"], "controller/nominal": ["same", "paper"]}
    values = ["sim.T=2.5", "sim.dt=0.002", "controller.c1=[3,4]", "controller.rbf.seed=7", "plant.M_o=1.2",
              "disturbance.scale=0.5", "initial.x1=[0.1,0.2]", "saturation.enabled=false", "sim.log_every=5",
              "metrics.settle_tol=0.01", "rerun.enabled=false", "+controller.nominal.M_o=1.1", "sim.T=${sim.dt}"]
    group = st.sampled_from(sorted(groups)).flatmap(lambda g: st.sampled_from(groups[g]).map(lambda o: f"{g}={o}"))
    overrides = st.lists(st.one_of(group, st.sampled_from(values)), max_size=5)

    register()
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
            composer = _Composer("config", [])

            @settings(max_examples=25, deadline=None)
            @given(overrides)
            def same(combo):
                try:
                    expected = OmegaConf.to_container(compose(config_name="config", overrides=combo), resolve=False)
                except Exception as exc:
                    with pytest.raises(type(exc)):
                        composer.compose(combo)
                    return
                assert OmegaConf.to_container(composer.compose(combo), resolve=False) == expected

            same()
    finally:
        GlobalHydra.instance().clear()
