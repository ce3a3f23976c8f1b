"""A line on the terminal says what is on disk, after it is there; every stop is a recorded stop; no worker
outlives its sweep.

In-process (``tests/in_process.py``) where only heli's own behaviour is the point; real
processes where a signal or a killed parent is.
"""

from __future__ import annotations

import contextlib
import errno
import importlib
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from in_process import heli_main

#: A sweep job's line (``launch.task._job_line``): ``k/N name: status, rmse ..., wall time X s``.
JOB_LINE = re.compile(r"^(?P<num>\d+/\d+) (?P<name>\S+): (?P<status>[a-z_]+), .*, wall time (?P<wall>[0-9.]+) s$")
#: A failed sweep job's line: ``error k/N name: the error``.
ERROR_LINE = re.compile(r"^error (?P<num>\d+/\d+) (?P<name>\S+): (?P<error>.+)$")
SHORT = ["sim.T=0.2"]


class Witness(io.StringIO):
    """An output stream that notes, as each job line is written, what that job's ``metrics.json`` held then."""

    def __init__(self, sweep: Path):
        super().__init__()
        self.sweep = sweep
        self.seen: list[tuple[dict, dict | None]] = []  #: (the line's fields, metrics.json at that moment or None)

    def write(self, text: str) -> int:
        for line in text.splitlines():
            found = JOB_LINE.match(line) or ERROR_LINE.match(line)
            if found:
                fields = found.groupdict()
                fields.setdefault("status", "error")
                metrics = self.sweep / fields["name"] / "metrics.json"
                self.seen.append((fields, json.loads(metrics.read_text()) if metrics.is_file() else None))
        return super().write(text)


def witnessed_sweep(sweep: Path, *args: str) -> tuple[int, list]:
    """``heli run -m ARGS hydra.sweep.dir=SWEEP`` in this process; its exit code and the job lines it wrote."""
    from heli_cli.cli.app import main

    out, err = Witness(sweep), Witness(sweep)
    argv, code = sys.argv, 0
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        sys.argv = ["heli", "run", "-m", *args, f"hydra.sweep.dir={sweep}"]
        try:
            main()
        except SystemExit as exc:
            code = exc.code
        finally:
            sys.argv = argv
    return code, out.seen + err.seen


def assert_lines_say_what_is_on_disk(seen: list, jobs: int) -> None:
    assert len(seen) == jobs, seen
    for fields, metrics in seen:
        assert metrics is not None, f"{fields['name']}: its line came before its metrics.json"
        assert fields["status"] == metrics["status"], (fields, metrics["status"])
        if "wall" in fields:
            assert fields["wall"] == f"{metrics['wall_time_s']:.2f}", (fields["wall"], metrics["wall_time_s"])


def test_batched_job_lines_come_after_the_metrics_json_they_report(in_tmp):
    code, seen = witnessed_sweep(in_tmp / "sweep", "case=1,2,3", *SHORT)
    assert code == 0
    assert_lines_say_what_is_on_disk(seen, 3)
    assert {fields["status"] for fields, _ in seen} == {"ok"}


def test_batched_job_line_says_a_write_that_failed(in_tmp, monkeypatch):
    import heli_cli.launch.job as job

    def full_disk(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(job, "write_timeseries", full_disk)
    code, seen = witnessed_sweep(in_tmp / "sweep", "case=1,2", *SHORT)
    assert code == 1
    assert_lines_say_what_is_on_disk(seen, 2)
    assert {fields["status"] for fields, _ in seen} == {"error"}


def test_batched_job_stopped_after_its_snapshot_records_the_stop(in_tmp, monkeypatch):
    """A signal between a job's ``.hydra/`` and its task leaves metrics.json ``interrupted``, not a bare snapshot."""
    import hydra.core.utils as hydra_utils

    real, calls = hydra_utils.env_override, []

    @contextlib.contextmanager
    def stopped_at_the_second(env):  # what a SIGTERM raises at that moment (cli.common.signals_interrupt)
        calls.append(env)
        if len(calls) == 2:
            raise KeyboardInterrupt
        with real(env):
            yield

    monkeypatch.setattr(hydra_utils, "env_override", stopped_at_the_second)
    sweep = in_tmp / "sweep"
    done = heli_main("run", "-m", "disturbance.scale=0.5,0.75,1", *SHORT, f"hydra.sweep.dir={sweep}")
    assert done.returncode == 130, done.stderr
    statuses = {p.parent.name.split("_")[0]: json.loads(p.read_text())["status"] for p in sweep.glob("*/metrics.json")}
    assert statuses == {"0": "ok", "1": "interrupted"}, statuses
    assert sorted(p.name.split("_")[0] for p in sweep.iterdir() if p.is_dir()) == ["0", "1"]  # job 2 never began


def test_batched_job_stopped_before_its_snapshot_leaves_no_empty_folder(in_tmp, monkeypatch):
    """A signal between a job's new folder and its ``.hydra/``: the job did not begin, so it has no folder."""
    import hydra.core.utils as hydra_utils

    real, calls = hydra_utils.configure_log, []

    def stopped_in_the_second_job(*args, **kwargs):  # the job's logging: its folder made, its snapshot not yet
        if sys._getframe(1).f_code.co_name == "_run_job":
            calls.append(args)
            if len(calls) == 2:
                raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(hydra_utils, "configure_log", stopped_in_the_second_job)
    sweep = in_tmp / "sweep"
    done = heli_main("run", "-m", "disturbance.scale=0.5,0.75,1", *SHORT, f"hydra.sweep.dir={sweep}")
    assert done.returncode == 130, done.stderr
    folders = sorted(p.name.split("_")[0] for p in sweep.iterdir() if p.is_dir())
    assert folders == ["0"], folders
    assert json.loads(next(sweep.glob("0_*/metrics.json")).read_text())["status"] == "ok"


def test_an_error_a_signal_left_behind_is_reported_as_the_stop(in_tmp, monkeypatch):
    """Hydra's config reader closes, in its ``finally``, a file a signal kept it from opening: the
    ``UnboundLocalError`` it raises there was reported as a bad config (exit 2); it is the stop (exit 130)."""
    from heli_cli.errors import ConfigError
    from heli_cli.launch.task import SingleRun

    def composition_stopped(self, args, parsed=None):
        try:
            raise KeyboardInterrupt  # what cli.common.signals_interrupt raises inside the library's read
        finally:
            raise ConfigError("override", "cannot access local variable 'f' where it is not associated with a value")

    monkeypatch.setattr(SingleRun, "__init__", composition_stopped)
    done = heli_main("run", *SHORT, "hydra.run.dir=r")
    assert done.returncode == 130, done.stderr
    assert done.stderr == "heli: error: interrupted before the run folder was made; nothing was written\n"
    assert not (in_tmp / "r").exists()


def test_a_signal_during_an_import_is_raised_once_the_import_is_done(tmp_path, monkeypatch):
    """Raised inside importlib it could leave the import lock held (another thread's import then waits for good)
    or be swallowed by importlib's cleanup; it comes right after the import instead."""
    from heli_cli.cli.common import signals_interrupt

    (tmp_path / "heli_signal_mid_import.py").write_text(
        "import os, signal, time\nos.kill(os.getpid(), signal.SIGTERM)\ntime.sleep(0.05)\nfinished = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    module, waited_out = None, False
    with pytest.raises(KeyboardInterrupt):
        with signals_interrupt():
            module = importlib.import_module("heli_signal_mid_import")
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:  # the signal comes again as soon as the import is over
                time.sleep(0.005)
            waited_out = True  # the block's end would raise a held signal too: this says it came inside the block
    assert module is not None and module.finished
    assert not waited_out, "the signal held back during the import was not sent again after it"
    sys.modules.pop("heli_signal_mid_import", None)


def test_a_signal_inside_omegaconf_is_raised_once_its_call_is_done_and_leaves_the_list_whole():
    """A SIGTERM that came inside OmegaConf's list assignment (a typed list: Hydra's ``hydra.overrides.task``),
    between the placeholder it appends and the item, left the list holding None: OmegaConf's own flag context
    then raised AttributeError on its way out, or the next write to the list did, where the stop was meant."""
    from dataclasses import dataclass, field

    from omegaconf import OmegaConf

    from heli_cli.cli.common import signals_interrupt

    @dataclass
    class Overrides:
        task: list[str] = field(default_factory=lambda: ["a=1"])

    cfg = OmegaConf.structured(Overrides)
    sent = []

    def signal_between_placeholder_and_item(frame, event, arg):  # ListConfig.append -> _set_item_impl
        if event == "call" and frame.f_code.co_name == "_set_item_impl" and frame.f_back.f_code.co_name == "append" \
                and not sent:
            sent.append(True)
            os.kill(os.getpid(), signal.SIGTERM)

    waited_out = False
    with pytest.raises(KeyboardInterrupt):
        with signals_interrupt():
            sys.settrace(signal_between_placeholder_and_item)
            try:
                cfg.task = ["b=2", "c=3"]
            finally:
                sys.settrace(None)
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:  # the signal comes again as soon as OmegaConf's call is over
                time.sleep(0.005)
            waited_out = True
    assert sent and not waited_out, "the signal held back inside OmegaConf was not sent again after it"
    assert list(cfg.task) == ["b=2", "c=3"]
    cfg.task = ["d=4"]  # the list takes the next write
    assert list(cfg.task) == ["d=4"]


def test_a_signal_held_back_as_the_block_ends_is_raised_there_and_not_sent_again(tmp_path, monkeypatch):
    import threading

    from heli_cli.cli.common import signals_interrupt

    (tmp_path / "heli_signal_last_import.py").write_text("import os, signal\nos.kill(os.getpid(), signal.SIGTERM)\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(KeyboardInterrupt):
        with signals_interrupt():
            importlib.import_module("heli_signal_last_import")  # the block ends before the signal comes again
    assert "heli_signal_last_import" in sys.modules  # the import itself was not broken off
    sys.modules.pop("heli_signal_last_import")
    deadline = time.monotonic() + 5  # the timer that would send it again is gone (its default would end pytest)
    while any(isinstance(t, threading.Timer) for t in threading.enumerate()):
        assert time.monotonic() < deadline, "a timer still runs after the block"
        time.sleep(0.005)


# --- real processes: signals and killed parents --------------------------------------------------------------


def heli_process(cwd: Path, *args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "heli_cli", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kwargs)


def wait_for(condition, proc: subprocess.Popen, timeout: float = 60.0) -> None:
    """Until ``condition()`` holds; fails if the process ends first or ``timeout`` passes."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc.poll() is None, "heli ended before the state was reached"
        assert time.monotonic() < deadline, "the state was not reached in time"
        time.sleep(0.005)


def catches(pid: int, sig: int) -> bool:
    """Whether process ``pid`` has a handler for ``sig`` (its ``SigCgt`` mask in /proc)."""
    with open(f"/proc/{pid}/status") as status:
        mask = next(int(line.split()[1], 16) for line in status if line.startswith("SigCgt:"))
    return bool(mask >> (sig - 1) & 1)


def session_members(sid: int) -> list[int]:
    """The live processes of session ``sid`` (zombies left out), read from /proc."""
    members = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:  # ended meanwhile
            continue
        state, _ppid, _pgrp, session = stat.rsplit(")", 1)[1].split()[:4]
        if int(session) == sid and state != "Z":
            members.append(int(entry))
    return members


def stop(proc: subprocess.Popen, sig: int) -> tuple[str, str]:
    proc.send_signal(sig)
    try:
        return proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise AssertionError("heli did not end within 60 s of the signal")


def error_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("heli: error:")]


@pytest.mark.slow  # a real sweep stopped by a signal
def test_sigterm_on_a_batched_sweep_leaves_lines_that_match_the_disk(tmp_path):
    sweep = tmp_path / "sweep"
    proc = heli_process(tmp_path, "run", "-m", "case=1,2,3", "controller.rbf.seed=0,1", "sim.T=100",
                        f"hydra.sweep.dir={sweep}")
    wait_for(lambda: len(list(sweep.glob("*/.hydra"))) >= 2, proc)
    out, err = stop(proc, signal.SIGTERM)
    assert proc.returncode == 130 and "Traceback" not in err, err
    assert len(error_lines(err)) == 1 and "heli run --resume" in error_lines(err)[0]
    folders = [p for p in sweep.iterdir() if p.is_dir()]
    assert folders and all((p / "metrics.json").is_file() for p in folders), [sorted(os.listdir(p)) for p in folders]
    statuses = {p.name: json.loads((p / "metrics.json").read_text())["status"] for p in folders}
    for line in out.splitlines() + err.splitlines():
        found = JOB_LINE.match(line) or ERROR_LINE.match(line)
        if found:
            assert found.groupdict().get("status", "error") == statuses.get(found["name"]), (line, statuses)


@pytest.mark.slow  # a real sweep stopped by a signal
def test_sigterm_stops_heli_experiment_as_it_stops_heli_run(tmp_path):
    """The job that runs records ``interrupted``, the table is written, one line says how to finish it."""
    proc = heli_process(tmp_path, "experiment", "paper_cases", "sim.T=20", "sim.backend=numpy", "rerun.enabled=false")
    wait_for(lambda: list(tmp_path.glob("outputs/experiments/paper_cases/*/*/0_*/.hydra/config.yaml")), proc)
    _, err = stop(proc, signal.SIGTERM)  # job 0 simulates on numpy (20 s of simulated time: seconds)
    assert proc.returncode == 130 and "Traceback" not in err, (proc.returncode, err)
    (sweep,) = tmp_path.glob("outputs/experiments/paper_cases/*/*")
    (line,) = error_lines(err)
    assert line.startswith("heli: error: interrupted; finished jobs are kept in") and "(table written)" in line
    assert f"heli experiment paper_cases --resume {sweep.relative_to(tmp_path)}" in line
    (job,) = sweep.glob("0_*/metrics.json")
    assert json.loads(job.read_text())["status"] == "interrupted"
    assert (sweep / "metrics.csv").is_file() and "interrupted" in (sweep / "metrics.csv").read_text()


def test_sigterm_before_the_run_folder_exists_says_nothing_was_written(tmp_path):
    run_dir = tmp_path / "run"
    proc = heli_process(tmp_path, "run", "sim.T=20", f"hydra.run.dir={run_dir}")
    wait_for(lambda: catches(proc.pid, signal.SIGTERM), proc)  # heli handles it now; it composes the config first
    _, err = stop(proc, signal.SIGTERM)
    assert proc.returncode == 130 and "Traceback" not in err, err
    (line,) = error_lines(err)
    if (run_dir / "metrics.json").is_file():  # the signal came late: what the folder holds is said
        status = json.loads((run_dir / "metrics.json").read_text())["status"]
        assert line == f"heli: error: interrupted; run holds metrics.json with status '{status}'", line
    else:
        assert not run_dir.exists()
        assert line == "heli: error: interrupted before the run folder was made; nothing was written", line


@pytest.mark.slow  # a real sweep stopped by a signal
@pytest.mark.parametrize("launcher", ["batched", "joblib"])
def test_a_killed_sweep_leaves_no_worker_behind(tmp_path, launcher):
    """kill -9 of ``heli run -m``: its workers end with it (heli's own, mid-simulation; joblib's loky workers,
    mid-job and idle) and write no job folder afterwards."""
    sweep = tmp_path / "sweep"
    # each job simulates 8000 s on the kernel (log every 1000 steps): ~20 s, far beyond the wait below
    args = ["run", "-m", "sim.T=8000", "sim.log_every=1000", "rerun.enabled=false", f"hydra/launcher={launcher}",
            f"hydra.sweep.dir={sweep}"]
    if launcher == "joblib":  # two jobs on three workers: one of them never gets a job
        args += ["case=1,2", "hydra.launcher.n_jobs=3"]
    else:
        args += ["case=1,2,3"]
    proc = subprocess.Popen([sys.executable, "-m", "heli_cli", *args], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        if launcher == "joblib":  # both jobs begun, each in a loky worker
            wait_for(lambda: len(list(sweep.glob("*/.hydra"))) >= 2, proc)
        else:  # the sweep launched: the check started its first simulations on heli's workers
            wait_for(lambda: (sweep / "multirun.yaml").is_file(), proc)
        assert len(session_members(proc.pid)) >= 2, "no worker process to outlive the sweep"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 5
        while session_members(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert session_members(proc.pid) == [], "worker processes outlived their sweep"
        assert list(sweep.glob("*/metrics.json")) == []
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)


def test_a_stop_during_the_check_is_one_line_and_exit_130(in_tmp, monkeypatch):
    """Ctrl-C while ``heli run`` checks its arguments (a sweep's check can take seconds): no folder exists yet."""
    from heli_cli.launch import run as launch_run

    def stopped(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(launch_run, "prepare", stopped)
    done = heli_main("run", "-m", "case=1,2", *SHORT, "hydra.sweep.dir=sw")
    assert done.returncode == 130, done.stderr
    assert done.stderr == "heli: error: interrupted before the run folder was made; nothing was written\n"
    assert not (in_tmp / "sw").exists()
