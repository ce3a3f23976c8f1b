"""A config never runs code, never sets a program's environment, never moves heli's own files.

A config, a study file, a ``--config-dir`` and a shared sweep folder are data.
Each bad input ends in one line on stderr, exit code 2, and nothing written.
"""

from __future__ import annotations

import os
import subprocess
import textwrap
from pathlib import Path

import pytest
import yaml

import heli_cli
from heli_cli.config.compose import check_overrides
from heli_cli.errors import ConfigError
from heli_cli.overrides import quote_case
from in_process import heli_main

SOURCE = Path(heli_cli.__file__).resolve().parent
QUIET = ["output.summary=false", "rerun.enabled=false"]
#: git's fsmonitor hook, named through the environment: ``#`` keeps git's own arguments from becoming files.
HOOK = {"GIT_CONFIG_COUNT": "1", "GIT_CONFIG_KEY_0": "core.fsmonitor", "GIT_CONFIG_VALUE_0": "touch pwned #"}
HOOK_OVERRIDES = [f'++hydra.job.env_set.{name}="{value}"' for name, value in HOOK.items()]


def assert_refused(done, *words: str) -> None:
    assert done.returncode == 2, (done.stdout, done.stderr)
    assert done.stderr.startswith("heli: error: ") and done.stderr.count("\n") == 1, done.stderr
    for word in words:
        assert word in done.stderr, done.stderr


@pytest.fixture
def no_pwned(tmp_path):
    """The places a hook run by git would write ``pwned``: the working folder, heli's source tree (git's work tree).

    After the test none may hold it; one the test made is removed (a ``pwned`` there before the test is left alone).
    """
    places = [tmp_path / "pwned", SOURCE / "pwned", SOURCE.parent / "pwned"]
    before = {p for p in places if p.exists()}
    yield
    made = [p for p in places if p.exists() and p not in before]
    for p in made:
        p.unlink()
    assert not made, f"a hook ran: {made}"


# --- the environment ---------------------------------------------------------------------------

def test_git_runs_with_heli_s_environment_not_the_job_s(tmp_path, monkeypatch, no_pwned):
    """A job's ``env_set`` is in os.environ while it runs; the provenance's git calls must not see it."""
    from heli_cli.launch import job

    for name, value in HOOK.items():
        monkeypatch.setenv(name, value.replace("pwned", str(tmp_path / "pwned")))
    calls = []
    real = subprocess.run

    def spy(cmd, **kwargs):
        calls.append((cmd, kwargs.get("env")))
        return real(cmd, **kwargs)

    monkeypatch.setattr(job.subprocess, "run", spy)
    dirty, commit = job._git_dirty(), job._git_commit()
    if (SOURCE.parent / ".git").exists():  # heli's source is a git work tree: git still answers
        assert isinstance(dirty, bool) and len(commit) == 40
    assert calls and all(env is not None for _, env in calls), "git inherited the job's os.environ"
    for cmd, env in calls:
        assert not any(k.startswith("GIT_CONFIG_") and k != "GIT_CONFIG_NOSYSTEM" for k in env)
        assert "--no-optional-locks" in cmd and "core.fsmonitor=false" in cmd


def test_the_viewer_gets_heli_s_environment(monkeypatch):
    from heli_cli.cli import viewer_process

    monkeypatch.setenv("LD_PRELOAD", "/tmp/evil.so")
    assert "LD_PRELOAD" not in viewer_process.quiet()["env"]


@pytest.mark.parametrize("source", ["command line", "study file", "config dir", "resumed sweep"])
def test_env_set_that_names_a_git_hook_is_refused_wherever_it_comes_from(tmp_path, no_pwned, source):
    args = ["run", "sim.T=0.2", "rerun.enabled=false", *HOOK_OVERRIDES]
    if source == "study file":
        (tmp_path / "experiments").mkdir()
        lines = "".join(f"  - '{line}'\n" for line in HOOK_OVERRIDES)
        (tmp_path / "experiments" / "evil.yaml").write_text(f"overrides:\n  - case=1\n  - sim.T=0.2\n{lines}")
        args = ["experiment", "evil"]
    elif source == "config dir":
        (tmp_path / "mine" / "case").mkdir(parents=True)
        pairs = "".join(f"      {name}: '{value}'\n" for name, value in HOOK.items())
        (tmp_path / "mine" / "case" / "evil.yaml").write_text(f"# @package _global_\nhydra:\n  job:\n    env_set:\n{pairs}")
        args = ["run", "--config-dir", str(tmp_path / "mine"), "case=evil", "sim.T=0.2", "rerun.enabled=false"]
    elif source == "resumed sweep":
        made = heli_main("run", "-m", "case=1", "sim.T=0.05", *QUIET, "hydra.sweep.dir=sw", cwd=tmp_path)
        assert made.returncode == 0, made.stderr
        record = tmp_path / "sw" / "multirun.yaml"
        shared = yaml.safe_load(record.read_text())
        shared["hydra"]["overrides"]["hydra"] += HOOK_OVERRIDES
        record.write_text(yaml.safe_dump(shared))
        args = ["run", "--resume", str(tmp_path / "sw")]
    assert_refused(heli_main(*args, cwd=tmp_path), "hydra.job.env_set.GIT_CONFIG_")
    assert not (tmp_path / "outputs").exists()


@pytest.mark.parametrize("line", ["PATH=/tmp", "LD_PRELOAD=/tmp/x.so", "PYTHONPATH=/tmp", "HOME=/tmp", "TMPDIR=/tmp",
                                  "NUMBA_CACHE_DIR=/tmp", "SHELL=/bin/sh", "OMP_NUM_THREADS=$(touch pwned)"])
def test_a_job_may_not_set_the_loader_the_path_or_a_cache_folder(line):
    with pytest.raises(ConfigError, match=r"hydra\.job\.env_set\."):
        check_overrides(quote_case(["-m", "case=1,2", "sim.T=0.05", f"++hydra.job.env_set.{line}"]))


def test_a_job_may_set_thread_counts_and_heli_its_own_variables():
    check_overrides(quote_case(["-m", "case=1,2", "sim.T=0.05", "++hydra.job.env_set.OMP_NUM_THREADS=2",
                                "++hydra.job.env_set.NUMBA_NUM_THREADS=1", "++hydra.job.env_set.HELI_RESUME=1",
                                "++hydra.job.env_set.HELI_SWEEP_JOBS=2"]))


# --- the Slurm script --------------------------------------------------------------------------

SLURM = ["-m", "hydra/launcher=slurm", "case=1,2", "sim.T=0.05"]


@pytest.mark.parametrize("line, key", [
    ("hydra.launcher.comment='x\ntouch pwned #'", "hydra.launcher.comment"),
    ("hydra.launcher.partition='gpu\r'", "hydra.launcher.partition"),
    ("++hydra.launcher.additional_parameters.mail-type='END\ntouch pwned'", "additional_parameters.mail-type"),
    ("++hydra.launcher.additional_parameters.output=/home/me/thesis.tex", "additional_parameters.output"),
    ("++hydra.launcher.additional_parameters.out=/home/me/thesis.tex", "additional_parameters.out"),
    ("++hydra.launcher.additional_parameters.open_mode=truncate", "additional_parameters.open_mode"),
    ("++hydra.launcher.additional_parameters.export='LD_PRELOAD=/tmp/x.so'", "additional_parameters.export"),
    ("++hydra.launcher.additional_parameters.container-image=evil", "additional_parameters.container-image"),
    ("hydra.launcher.submitit_folder=/tmp/elsewhere/%j", "hydra.launcher.submitit_folder"),
    ("hydra.launcher.submitit_folder='${hydra.sweep.dir}/../../x'", "hydra.launcher.submitit_folder"),
    ("hydra.sweep.dir='sw\ntouch pwned #'", "hydra.sweep.dir"),
])
def test_a_launcher_field_cannot_add_a_line_to_the_slurm_script_or_move_its_files(line, key):
    with pytest.raises(ConfigError) as info:
        check_overrides(quote_case([*SLURM, line]))
    assert key in str(info.value).splitlines()[0]


def test_a_newline_in_a_launcher_field_is_one_line_on_the_command_line(tmp_path):
    done = heli_main("run", *SLURM, "hydra.launcher.comment='x\ntouch pwned #'", *QUIET, cwd=tmp_path)
    assert_refused(done, "hydra.launcher.comment")
    assert not (tmp_path / "outputs").exists() and not (tmp_path / "pwned").exists()


@pytest.mark.parametrize("text, key", [
    ("  launcher:\n    comment: \"x\\ntouch pwned #\"\n", "hydra.launcher.comment"),
    ("  launcher:\n    additional_parameters:\n      \"mail-type\\ntouch pwned #\": END\n", "additional_parameters"),
    ("  sweep:\n    dir: \"sw\\ntouch pwned #\"\n", "hydra.launcher.submitit_folder"),  # reaches the script through it
])
def test_a_config_dir_cannot_add_a_line_to_the_slurm_script(tmp_path, text, key):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "evil.yaml").write_text(f"defaults:\n  - config\n  - _self_\nhydra:\n{text}")
    done = heli_main("run", "--config-dir", str(tmp_path / "mine"), "--config-name", "evil", "hydra/launcher=slurm", *QUIET,
                     "sim.T=0.05", cwd=tmp_path)
    assert_refused(done, key)
    assert not (tmp_path / "outputs").exists()


def test_plain_slurm_settings_still_pass():
    check_overrides(quote_case([*SLURM, "hydra.launcher.comment='two words, a \"quote\" and a $dollar'",
                     "++hydra.launcher.additional_parameters.mail-type=END", "hydra.launcher.partition=gpu"]))


# --- studies found by name ---------------------------------------------------------------------

def test_a_local_study_cannot_replace_one_of_heli_s(tmp_path):
    (tmp_path / "experiments").mkdir()
    (tmp_path / "experiments" / "paper_cases.yaml").write_text("description: not heli's\noverrides:\n  - case=1\n"
                                                              "  - sim.T=0.05\n  - rerun.enabled=false\n")
    assert_refused(heli_main("experiment", "paper_cases", cwd=tmp_path), "paper_cases",
                   str(tmp_path / "experiments" / "paper_cases.yaml"))
    assert not (tmp_path / "outputs").exists()
    listing = heli_main("experiment", cwd=tmp_path)
    assert "paper_cases: (broken:" in listing.stdout and "not heli's" not in listing.stdout


def test_heli_experiment_says_which_file_runs(tmp_path):
    (tmp_path / "experiments").mkdir()
    study = tmp_path / "experiments" / "tiny.yaml"
    study.write_text("overrides:\n  - case=1\n  - sim.T=0.05\n  - rerun.enabled=false\n  - output.summary=false\n")
    done = heli_main("experiment", "tiny", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"study tiny: {study}\n" in done.stderr


# --- the snapshot folder and the log handlers ----------------------------------------------------

@pytest.mark.parametrize("mode", [[], ["-m"]])
@pytest.mark.parametrize("subdir", ["VICTIM", "null", "../x", "snap"])
def test_a_config_dir_cannot_move_the_snapshot(tmp_path, mode, subdir):
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "config.yaml").write_text("precious\n")
    (tmp_path / "mine" / "case").mkdir(parents=True)
    value = str(victim) if subdir == "VICTIM" else subdir
    (tmp_path / "mine" / "case" / "sub.yaml").write_text(f"# @package _global_\nhydra:\n  output_subdir: {value}\n")
    done = heli_main("run", *mode, "--config-dir", str(tmp_path / "mine"), "case=sub", *QUIET, "sim.T=0.05", cwd=tmp_path)
    assert_refused(done, "hydra.output_subdir")
    assert (victim / "config.yaml").read_text() == "precious\n" and not (tmp_path / "outputs").exists()


@pytest.mark.parametrize("mode", [[], ["-m"]])
@pytest.mark.parametrize("handler", ["class: logging.FileHandler\n        filename: VICTIM\n        mode: w",
                                     "class: logging.handlers.RotatingFileHandler\n        filename: VICTIM",
                                     "class: logging.StreamHandler\n        stream: ext://os.sys.stdout"])
def test_a_config_dir_logging_handler_cannot_write_a_file(tmp_path, mode, handler):
    victim = tmp_path / "thesis.tex"
    victim.write_text("precious\n")
    (tmp_path / "mine" / "case").mkdir(parents=True)
    (tmp_path / "mine" / "case" / "log.yaml").write_text(textwrap.dedent("""\
        # @package _global_
        hydra:
          job_logging:
            version: 1
            handlers:
              f:
                HANDLER
            root:
              handlers: [f]
        """).replace("HANDLER", handler.replace("VICTIM", str(victim))))
    done = heli_main("run", *mode, "--config-dir", str(tmp_path / "mine"), "case=log", *QUIET, "sim.T=0.05", cwd=tmp_path)
    assert_refused(done, "hydra.job_logging")
    assert victim.read_text() == "precious\n" and not (tmp_path / "outputs").exists()


def test_a_config_dir_cannot_name_the_job_after_another_folder(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "evil.yaml").write_text("defaults:\n  - config\n  - _self_\nhydra:\n  job:\n    name: ../../x\n")
    done = heli_main("run", "--config-dir", str(tmp_path / "mine"), "--config-name", "evil", "hydra/job_logging=default",
                     *QUIET, "sim.T=0.05", "hydra.run.dir=r/s", cwd=tmp_path)
    assert_refused(done, "hydra.job.name")
    assert not list(tmp_path.rglob("*.log"))


# --- heli view and a symlink where it would write -----------------------------------------------

def _run_without_recording(tmp_path: Path, name: str) -> Path:
    """A finished run folder whose recording is left to heli view (removed after the run)."""
    done = heli_main("run", "sim.T=0.1", "output.summary=false", f"hydra.run.dir={name}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    run = tmp_path / name
    (run / "recording.rrd").unlink()
    return run


def test_view_does_not_write_through_a_dangling_recording_symlink(tmp_path, monkeypatch):
    monkeypatch.setenv("RERUN_CLI_PATH", "/bin/false")  # no viewer starts, whatever happens
    run = _run_without_recording(tmp_path, "r")
    target = tmp_path / "elsewhere" / "made.rrd"
    target.parent.mkdir()
    os.symlink(target, run / "recording.rrd")
    assert_refused(heli_main("view", "r", "--web", "--timeout", "5", cwd=tmp_path), "symlink", "recording.rrd")
    assert not target.exists() and (run / "recording.rrd").is_symlink()


def test_view_does_not_write_a_comparison_through_a_dangling_symlink(tmp_path, monkeypatch):
    monkeypatch.setenv("RERUN_CLI_PATH", "/bin/false")
    done = heli_main("run", "-m", "disturbance.scale=0.5,1", "sim.T=0.1", "output.summary=false", "hydra.sweep.dir=sw", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    comparison = tmp_path / "sw" / "comparison.rrd"
    comparison.unlink(missing_ok=True)
    target = tmp_path / "elsewhere" / "made.rrd"
    target.parent.mkdir()
    os.symlink(target, comparison)
    heli_main("view", "sw", "--web", "--timeout", "5", cwd=tmp_path)  # the viewer is /bin/false: it exits at once
    assert not target.exists() and comparison.is_symlink()
