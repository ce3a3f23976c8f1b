"""One line where a traceback was, and a sweep too large refused.

A snapshot or sweep table the system will not take (a size limit, a full disk, a
read-only folder) is one line naming the file and the reason, with the run
recorded as ``error`` where it can be; flags may follow overrides, and heli's own
arguments are never shown; a ``glob`` selects a group's options or is refused
naming the key; a sweep larger than ``--max-jobs`` is refused, counted without
being expanded, and a long check shows its progress on a terminal.
"""

from __future__ import annotations

import errno
import io
import json
import os
import subprocess
import sys
from pathlib import Path

from omegaconf import OmegaConf

from in_process import heli_main
from file_limits import limit_file_size
from paths import ROOT

QUIET = ("rerun.enabled=false", "output.summary=false")


def _one_error_line(done, *words: str) -> str:
    """The single ``heli: error:`` line of ``done``'s stderr, which names every one of ``words``."""
    assert "Traceback" not in done.stderr and "usage:" not in done.stderr, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    errors = [line for line in lines if line.startswith("heli: error:")]
    assert len(errors) == 1, done.stderr
    for word in words:
        assert word in errors[0], errors[0]
    return errors[0]


def _refuse_replace(monkeypatch, names: set[str], code: int) -> None:
    """``os.replace`` onto a file called one of ``names`` fails with ``code`` (a full disk, a read-only folder)."""
    real = os.replace

    def replace(src, dst, *args, **kwargs):
        if Path(dst).name in names:
            raise OSError(code, os.strerror(code))
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", replace)


# --- the snapshot -------------------------------------------------------------------------------------

def test_a_snapshot_past_a_size_limit_is_one_line_and_the_run_is_error(tmp_path):
    """RLIMIT_FSIZE 1000: config.yaml does not fit, the error's metrics.json does; no partial snapshot file."""
    run = subprocess.run([sys.executable, "-m", "heli_cli", "run", "sim.T=0.05", "hydra.run.dir=r", *QUIET],
                         cwd=tmp_path, capture_output=True, text=True, timeout=120, preexec_fn=limit_file_size(1000))
    assert run.returncode == 1, run.stderr
    assert "Traceback" not in run.stderr and run.stderr.count("\n") == 1, run.stderr
    assert ".hydra/config.yaml not written: File too large" in run.stderr
    folder = tmp_path / "r"
    assert not (folder / ".hydra" / "config.yaml").exists() and not list(folder.rglob("*.tmp"))
    payload = json.loads((folder / "metrics.json").read_text())
    assert payload["status"] == "error" and ".hydra/config.yaml" in payload["error"]


def test_a_snapshot_folder_that_cannot_be_made_is_one_line(in_tmp, monkeypatch):
    """A run folder that takes no ``.hydra/`` (read-only): one line, the run ``error`` in its metrics.json."""
    real = Path.mkdir

    def mkdir(self, *args, **kwargs):
        if self.name == ".hydra":
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self))
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", mkdir)
    done = heli_main("run", "sim.T=0.05", "hydra.run.dir=r", *QUIET)
    assert done.returncode == 1
    _one_error_line(done, ".hydra not written", os.strerror(errno.EROFS))
    payload = json.loads((in_tmp / "r" / "metrics.json").read_text())
    assert payload["status"] == "error" and payload["error"].startswith(".hydra not written")


def test_a_run_snapshot_is_the_text_hydra_writes(in_tmp):
    """config.yaml, hydra.yaml and overrides.yaml hold what Hydra's own writer (OmegaConf.to_yaml) makes."""
    from heli_cli.config.compose import compose_config

    args = ['case="2"', "controller.c1=[10,15.5]", "notes='héllo: wörld'", *QUIET]
    done = heli_main("run", *args, "hydra.run.dir=r")
    assert done.returncode == 0, done.stderr
    snapshot = in_tmp / "r" / ".hydra"
    assert (snapshot / "config.yaml").read_text(encoding="utf-8") == OmegaConf.to_yaml(compose_config(*args))
    assert (snapshot / "overrides.yaml").read_text() == OmegaConf.to_yaml(OmegaConf.create(args))
    hydra = (snapshot / "hydra.yaml").read_text(encoding="utf-8")
    assert OmegaConf.to_yaml(OmegaConf.load(snapshot / "hydra.yaml")) == hydra
    assert OmegaConf.load(snapshot / "hydra.yaml").hydra.runtime.output_dir == str(in_tmp / "r")


def test_a_sweep_jobs_snapshot_is_written_whole_or_not_at_all(in_tmp, monkeypatch):
    """The batched launcher writes ``.hydra/`` through the atomic writer: a refused hydra.yaml leaves no part of it."""
    _refuse_replace(monkeypatch, {"hydra.yaml"}, errno.ENOSPC)
    done = heli_main("run", "-m", "disturbance.scale=0.5,1", "sim.T=0.05", "hydra.sweep.dir=s", *QUIET)
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    job = next((in_tmp / "s").glob("0_*"))
    assert (job / ".hydra" / "config.yaml").is_file()
    assert not (job / ".hydra" / "hydra.yaml").exists() and not list(job.rglob("*.tmp"))


# --- the sweep table ----------------------------------------------------------------------------------

def test_a_sweep_table_the_disk_refuses_is_one_line_and_the_jobs_stay(in_tmp, monkeypatch):
    """A full disk at metrics.csv, then ``--resume`` on a folder that takes no file: one line naming the table
    file and the reason, exit 1, the job records as they were."""
    with monkeypatch.context() as patch:
        _refuse_replace(patch, {"metrics.csv"}, errno.ENOSPC)
        done = heli_main("run", "-m", "disturbance.scale=0.5,1", "sim.T=0.05", "hydra.sweep.dir=s", *QUIET)
    assert done.returncode == 1
    _one_error_line(done, "metrics.csv not written", os.strerror(errno.ENOSPC))
    assert (in_tmp / "s" / "metrics.parquet").is_file() and not (in_tmp / "s" / "metrics.csv").exists()
    records = {p: p.read_bytes() for p in (in_tmp / "s").glob("*/metrics.json")}
    assert len(records) == 2 and all(json.loads(b)["status"] == "ok" for b in records.values())

    _refuse_replace(monkeypatch, {"metrics.parquet", "metrics.csv"}, errno.EROFS)
    done = heli_main("run", "--resume", "s")
    assert done.returncode == 1
    _one_error_line(done, "metrics.parquet not written", os.strerror(errno.EROFS))
    assert {p: p.read_bytes() for p in (in_tmp / "s").glob("*/metrics.json")} == records


def test_an_interrupted_sweep_says_its_table_was_not_written(in_tmp, monkeypatch):
    """A signal, then a table the disk refuses: the interrupt's line says so (not "table written"), exit 130."""
    import heli_cli.launch.sweep as sweep

    real = sweep.call_hydra

    def interrupted(*args, **kwargs):
        real(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep, "call_hydra", interrupted)
    _refuse_replace(monkeypatch, {"metrics.parquet"}, errno.ENOSPC)
    done = heli_main("run", "-m", "disturbance.scale=0.5,1", "sim.T=0.05", "hydra.sweep.dir=s", *QUIET)
    assert done.returncode == 130
    line = _one_error_line(done, "interrupted", "metrics.parquet not written")
    assert "table written" not in line


# --- the command line ---------------------------------------------------------------------------------

def test_flags_after_overrides_are_taken_and_nothing_internal_is_shown(in_tmp):
    (in_tmp / "D").mkdir()
    done = heli_main("run", "sim.T=0.05", "--config-dir", "D", "hydra.run.dir=r", *QUIET)
    assert done.returncode == 0, done.stderr
    assert (in_tmp / "r" / "metrics.json").is_file()
    for flag in ("--bogus", "--config-dir"):  # an unknown flag; a flag without its value
        done = heli_main("run", "sim.T=0.05", *QUIET, flag)
        assert done.returncode == 2
        line = _one_error_line(done, flag)
        assert "hydra.run.dir" not in done.stderr and "env_set" not in line
    assert not (in_tmp / "outputs").exists()


def test_a_glob_selects_a_groups_options_and_is_refused_on_a_value(in_tmp):
    from heli_cli.config.compose import check_overrides

    args = check_overrides(["-m", "sim=glob(*)", "sim.T=0.05", "case=glob(*,exclude='[13]')"])  # base_sim: no option
    assert args == ["-m", 'sim="ivp","rk4"', "sim.T=0.05", 'case="2"']
    done = heli_main("run", "-m", "sim.T=glob(*)", *QUIET)
    assert done.returncode == 2
    _one_error_line(done, "sim.T", "group")
    done = heli_main("run", "-m", "case=glob(x*)", *QUIET)
    assert done.returncode == 2
    _one_error_line(done, "case", "selects no option", "1, 2, 3")
    assert not (in_tmp / "outputs").exists()


# --- a sweep's size -----------------------------------------------------------------------------------

def test_a_sweep_too_large_is_refused_from_its_count(in_tmp, monkeypatch):
    """range(1,100000000) is counted, never expanded: one line with the count, the limit and the flag."""
    import heli_cli.config.compose as compose
    import heli_cli.overrides as overrides

    def expanded(*args, **kwargs):
        raise AssertionError("the sweep was expanded")

    monkeypatch.setattr(compose, "split_jobs", expanded)
    monkeypatch.setattr(overrides, "split_jobs", expanded)
    done = heli_main("run", "-m", "sim.T=range(1,100000000)", "hydra/launcher=basic", *QUIET)
    assert done.returncode == 2
    _one_error_line(done, "99,999,999 jobs", "10,000", "--max-jobs")
    assert not (in_tmp / "outputs").exists()


def test_max_jobs_sets_the_limit(in_tmp):
    done = heli_main("run", "-m", "case=1,2,3", "--max-jobs", "2", "hydra/launcher=basic", *QUIET)
    assert done.returncode == 2
    _one_error_line(done, "3 jobs", "limit of 2", "--max-jobs 3")
    done = heli_main("run", "-m", "case=1,2,3", "--max-jobs", "none", *QUIET)
    assert done.returncode == 2
    _one_error_line(done, "--max-jobs", "'none'")
    assert not (in_tmp / "outputs").exists()
    assert "--max-jobs" in (ROOT / "README.md").read_text()


def test_jobs_are_counted_as_the_sweeper_makes_them():
    from heli_cli.overrides import count_jobs, split_jobs

    for sweep in (["a=1,2", "b=range(0,1,0.1)"], ["a=range(3,0,-1)", "+c=x,y", "a=4,5"], ["a=range(0,0.3,0.1)"],
                  ["a=shuffle(1,2,3)", "b=range(5)"], ["a=range(2,2)"]):
        assert count_jobs(sweep) == len(split_jobs(sweep)), sweep


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_long_check_shows_progress_on_a_terminal_only(monkeypatch):
    import heli_cli.config.compose as compose

    monkeypatch.setattr(compose, "CHECK_PROGRESS_MIN", 4, raising=False)  # "long", made short for the test
    monkeypatch.setenv("TERM", "xterm")
    for stream, shown in ((io.StringIO(), False), (_Terminal(), True)):
        monkeypatch.setattr(sys, "stderr", stream)
        compose.check_overrides(["-m", "controller.rbf.seed=range(0,4)", "sim.T=0.05"])
        assert ("checking the sweep's jobs" in stream.getvalue()) is shown
        assert ("4/4" in stream.getvalue()) is shown
