"""Readers that never hang and never trust what they read: FIFOs, alias bombs, huge sweeps, huge numbers,
a cut-short multirun.yaml and symlinks in a sweep that is resumed.

The folders are copies of one tiny real run and one tiny real sweep (made once for the module), then
damaged by hand. Each command runs in this process (``tests/in_process.py``) on a thread with a
deadline: a reader that blocks fails the test; a FIFO it blocks on is then opened for writing and
closed, which gives the reader an end of file and lets the thread finish.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import threading
from pathlib import Path

import pytest

from in_process import heli_main

from heli_cli.sinks.run_folder import read_payload, read_timeseries

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)

#: Seconds a command may take here (each takes well under one when its readers are bounded).
DEADLINE = 30


def alias_bomb(levels: int) -> str:
    """YAML of ``levels`` lists of nine aliases to the one before: 9**levels strings when walked, ~40 bytes a level."""
    names = "abcdefghijklmnopqrstuvwxyz"[:levels]
    return "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{n}: &{n} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, n in zip(names, names[1:]))


#: 9**9 (387 million) strings when walked, from 400 bytes; a reader that walked it would never end.
BOMB = alias_bomb(9)
#: 9**5 (59 000) strings: more than a reader takes, few enough that a reader that walks it still ends.
SMALL_BOMB = alias_bomb(5)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    """A real run (with its time series) and a real two-job sweep, short."""
    root = tmp_path_factory.mktemp("made")
    quick = ("rerun.enabled=false", "output.summary=false")
    done = heli_main("run", "sim.T=0.1", *quick, "hydra.run.dir=run", cwd=root)
    assert done.returncode == 0, done.stderr
    done = heli_main("run", "-m", "case=1,2", "sim.T=0.05", *quick, "hydra.sweep.dir=sw", cwd=root)
    assert done.returncode == 0, done.stderr
    return root


def copy(made: Path, name: str, to: Path) -> Path:
    shutil.copytree(made / name, to)
    return to


def fifo(path: Path) -> Path:
    path.unlink(missing_ok=True)
    os.mkfifo(path)
    return path


def release(paths) -> None:
    """Give a reader blocked on any of these FIFOs an end of file (a writer that opens and closes)."""
    for path in paths:
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:  # no reader waits on it
            pass


def bounded_call(function, *args, fifos=(), what: str = ""):
    """``function(*args)`` on a thread, failing the test if it does not end within ``DEADLINE``."""
    outcome = {}

    def run():
        try:
            outcome["value"] = function(*args)
        except BaseException as exc:  # raised again below, in the test's thread
            outcome["raised"] = exc

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(DEADLINE)
    blocked = thread.is_alive()
    if blocked:
        release(fifos)
        thread.join(DEADLINE)
    assert not blocked, f"{what or function.__name__} did not end within {DEADLINE} s (blocked on a reader)"
    if "raised" in outcome:
        raise outcome["raised"]
    return outcome["value"]


def bounded(*args: str, cwd: Path, fifos=()):
    """``heli ARGS`` in this process (a traceback in a real process is an exception here), within ``DEADLINE``."""
    return bounded_call(lambda: heli_main(*args, cwd=cwd), fifos=fifos, what=f"heli {' '.join(args)}")


def rows(text: str) -> list[list[str]]:
    """The rows of a CSV table printed by ``heli table -f csv``, header left out."""
    return list(csv.reader(text.splitlines()))[1:]


def one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in text, text
    return lines[0]


# --- the reader module -------------------------------------------------------------------------

def test_safe_read_opens_only_regular_files_of_bounded_size(tmp_path):
    from heli_cli.sinks import safe_read

    with pytest.raises(safe_read.Unreadable, match=r"^p: not a regular file \(a FIFO\)$"):
        safe_read.read_bytes(fifo(tmp_path / "p"), 100)
    (tmp_path / "zero").symlink_to("/dev/zero")
    with pytest.raises(safe_read.Unreadable, match=r"^zero: not a regular file \(a character device\)$"):
        safe_read.read_bytes(tmp_path / "zero", 100)
    (tmp_path / "big").write_bytes(b"x" * 101)
    with pytest.raises(safe_read.Unreadable, match=r"^big: 101 bytes, more than the 100 bytes heli reads$"):
        safe_read.read_bytes(tmp_path / "big", 100)
    with pytest.raises(FileNotFoundError):
        safe_read.read_bytes(tmp_path / "absent", 100)
    (tmp_path / "link").symlink_to(tmp_path / "big")  # a link to a regular file is read
    assert safe_read.read_bytes(tmp_path / "link", 200) == b"x" * 101


def test_yaml_is_refused_when_its_aliases_expand_too_far(tmp_path):
    from heli_cli.sinks import safe_read

    (tmp_path / "bomb.yaml").write_text(BOMB)
    with pytest.raises(safe_read.Unreadable, match=r"^bomb.yaml: 490329064 YAML nodes with its aliases expanded, "
                                                   r"more than the 10000 heli reads$"):
        safe_read.load_yaml(tmp_path / "bomb.yaml")
    (tmp_path / "loop.yaml").write_text("a: &a [1, *a]\n")
    with pytest.raises(safe_read.Unreadable, match=r"^loop.yaml: an alias to a node not complete"):
        safe_read.load_yaml(tmp_path / "loop.yaml")
    (tmp_path / "fine.yaml").write_text("base: &b {x: 1, y: [1, 2]}\ncopy: *b\n")  # a small alias is fine
    assert safe_read.load_yaml(tmp_path / "fine.yaml") == {"base": {"x": 1, "y": [1, 2]}, "copy": {"x": 1, "y": [1, 2]}}


def test_read_timeseries_refuses_a_fifo(made, tmp_path):
    run = copy(made, "run", tmp_path / "run")
    pipe = fifo(run / "timeseries.parquet")
    with pytest.raises(ValueError, match=r"^timeseries.parquet: not a regular file \(a FIFO\)$"):
        bounded_call(read_timeseries, run, fifos=[pipe])


# --- item 1: a FIFO in a run folder ---------------------------------------------------------------

def test_verify_with_a_fifo_time_series_says_so_and_ends(made, tmp_path):
    run = copy(made, "run", tmp_path / "run")
    pipe = fifo(run / "timeseries.parquet")
    done = bounded("verify", "run", cwd=tmp_path, fifos=[pipe])
    assert done.returncode == 1, done.stdout + done.stderr
    assert "  timeseries.parquet: not a regular file (a FIFO)" in done.stdout.splitlines()


@pytest.mark.parametrize("name", ["config.yaml", "hydra.yaml"])
def test_verify_with_a_fifo_snapshot_refuses_in_one_line(made, tmp_path, name):
    run = copy(made, "run", tmp_path / "run")
    pipe = fifo(run / ".hydra" / name)
    done = bounded("verify", "run", cwd=tmp_path, fifos=[pipe])
    assert done.returncode == 2
    assert one_line(done.stderr) == f"heli: error: run/.hydra/{name}: not a regular file (a FIFO)"


@pytest.mark.parametrize("name", ["config.yaml", "hydra.yaml"])
def test_diff_with_a_fifo_snapshot_says_the_config_is_not_compared(made, tmp_path, name):
    run = copy(made, "run", tmp_path / "run")
    copy(made, "run", tmp_path / "other")
    pipe = fifo(run / ".hydra" / name)
    done = bounded("diff", "run", "other", cwd=tmp_path, fifos=[pipe])
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert f"  A: run/.hydra/{name}: not a regular file (a FIFO)" in lines
    assert "config: not compared (a snapshot cannot be read)" in lines and "| rmse_z1_1" in done.stdout


def test_plot_with_a_fifo_config_snapshot_draws_the_figure(made, tmp_path):
    run = copy(made, "run", tmp_path / "run")
    pipe = fifo(run / ".hydra" / "config.yaml")
    done = bounded("plot", "run", "--format", "png", "--out", str(tmp_path / "fig"), cwd=tmp_path, fifos=[pipe])
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "fig.png").stat().st_size > 10_000


def test_table_and_runs_with_fifos_in_a_snapshot_list_the_jobs(made, tmp_path):
    """A job's effective values come from its snapshot; its overrides too when metrics.json is damaged."""
    root = tmp_path / "runs"
    one = copy(made, "run", root / "one")
    payload = json.loads((one / "metrics.json").read_text())
    payload["overrides"] += ["sim.dt=0.002", "controller=pd"]  # keys the other job takes from its snapshot
    (one / "metrics.json").write_text(json.dumps(payload))
    two = copy(made, "run", root / "two")
    pipes = [fifo(two / ".hydra" / n) for n in ("config.yaml", "hydra.yaml")]
    three = copy(made, "run", root / "three")
    (three / "metrics.json").write_text("[1]")
    pipes.append(fifo(three / ".hydra" / "overrides.yaml"))
    done = bounded("table", "runs", "-c", "controller,sim.dt,status", "-f", "csv", cwd=tmp_path, fifos=pipes)
    assert done.returncode == 0, done.stderr
    assert sorted(done.stdout.splitlines()[1:]) == [",,ok", "full,0.001,corrupt", "pd,0.002,ok"]
    done = bounded("runs", "runs", "--plain", cwd=tmp_path, fifos=pipes)
    assert done.returncode == 0, done.stderr
    assert len(done.stdout.splitlines()) == 4 and "corrupt" in done.stdout


# --- item 2: alias bombs, oversized files and sweeps ---------------------------------------------

def bombed(made: Path, at: Path) -> Path:
    """The run, its config snapshot with a small bomb under a key of its own."""
    run = copy(made, "run", at)
    config = run / ".hydra" / "config.yaml"
    config.write_text(config.read_text() + "bomb:\n" + "".join(f"  {line}\n" for line in SMALL_BOMB.splitlines()))
    return run


def test_an_alias_bomb_in_the_snapshot_is_refused_by_verify_diff_and_plot(made, tmp_path):
    bombed(made, tmp_path / "run")
    copy(made, "run", tmp_path / "other")
    refused = r"run/\.hydra/config\.yaml: \d+ YAML nodes with its aliases expanded, more than the 10000 heli reads"
    done = bounded("verify", "run", cwd=tmp_path)
    assert done.returncode == 2 and re.fullmatch(f"heli: error: {refused}", one_line(done.stderr))
    done = bounded("diff", "run", "other", cwd=tmp_path)
    assert done.returncode == 0 and re.search(f"^  A: {refused}$", done.stdout, re.M), done.stdout + done.stderr
    done = bounded("plot", "run", "--format", "png", "--out", str(tmp_path / "fig"), cwd=tmp_path)
    assert done.returncode == 0 and (tmp_path / "fig.png").is_file(), done.stderr


def test_an_oversized_snapshot_and_record_are_refused(made, tmp_path):
    run = copy(made, "run", tmp_path / "run")
    copy(made, "run", tmp_path / "other")
    with open(run / ".hydra" / "hydra.yaml", "a") as file:
        file.write("# " + "x" * (1 << 20) + "\n")
    done = bounded("diff", "run", "other", cwd=tmp_path)
    assert "  A: run/.hydra/hydra.yaml: 1 MiB, more than the 1 MiB heli reads" in done.stdout.splitlines()
    payload = json.loads((run / "metrics.json").read_text())
    payload["metrics"].update({f"m{i}": 0.0 for i in range(2000)})
    (run / "metrics.json").write_text(json.dumps(payload))
    assert read_payload(run / "metrics.json")["error"] == "metrics.json: metrics has 2045 entries, more than the 1000 heli reads"


def huge_sweep(made: Path, at: Path) -> Path:
    """The sweep of two cases, its multirun.yaml edited to sweep two more keys over 250 values (125 000 jobs)."""
    sweep = copy(made, "sw", at)
    marker = sweep / "multirun.yaml"
    text = marker.read_text()
    assert "\n    task:\n" in text
    marker.write_text(text.replace("\n    task:\n", "\n    task:\n    - sim.dt=range(1,251)\n    - controller.rbf.seed=range(0,250)\n"))
    return sweep


def test_a_sweep_defining_too_many_jobs_is_corrupt_in_table_and_runs(made, tmp_path):
    huge_sweep(made, tmp_path / "outputs" / "sw")
    reason = "multirun.yaml: defines 125000 jobs, more than the 100000 heli reads of a sweep"
    done = bounded("table", "outputs", "-c", "job,case,status,error", "-f", "csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert rows(done.stdout) == [["", "", "corrupt", reason], ["0", "1", "ok", ""], ["1", "2", "ok", ""]]
    done = bounded("runs", "outputs", "--plain", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert f"corrupt ({reason}); 2 ok" in done.stdout


# --- item 3: numbers too large for a table ---------------------------------------------------------

@pytest.mark.parametrize("value,digits", [(10**400, 401), (2**64, 20)], ids=["10**400", "2**64"])
def test_a_metric_beyond_64_bits_is_corrupt_for_table_runs_and_diff(made, tmp_path, value, digits):
    root = tmp_path / "runs"
    run = copy(made, "run", root / "big")
    copy(made, "run", tmp_path / "other")
    text = (run / "metrics.json").read_text()
    payload = json.loads(text)
    payload["metrics"]["violations_1"] = value
    (run / "metrics.json").write_text(json.dumps(payload))
    reason = f"metrics.json: metrics.violations_1 is an integer of {digits} digits, outside the 64-bit range heli reads"
    done = bounded("table", "runs", "-c", "status,error", "-f", "csv", cwd=tmp_path)
    assert done.returncode == 0 and rows(done.stdout) == [["corrupt", reason]], done.stdout + done.stderr
    done = bounded("runs", "runs", "--plain", cwd=tmp_path)
    assert done.returncode == 0 and "corrupt" in done.stdout.splitlines()[1], done.stdout + done.stderr
    done = bounded("diff", "runs/big", "other", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "A: runs/big  (corrupt)" in done.stdout and f"  A: {reason}" in done.stdout.splitlines()


# --- items 4 and 5: what a resume trusts ----------------------------------------------------------
# A resume that is not refused runs its sweep, whose signal handlers need the main thread: no deadline thread.

def tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"")
            for p in sorted(folder.rglob("*"))}


@pytest.mark.parametrize("cut", ["\n  overrides:\n", "\n  job:\n", "\nname: null\n"], ids=["before-overrides", "in-hydra", "after-hydra"])
def test_a_resume_refuses_a_multirun_yaml_cut_short(made, tmp_path, cut):
    sweep = copy(made, "sw", tmp_path / "sw")
    text = (sweep / "multirun.yaml").read_text()
    (sweep / "multirun.yaml").write_text(text[:text.index(cut) + 1])
    (next(sweep.glob("1_*")) / "metrics.json").unlink()  # a job to run again
    before = tree(sweep)
    done = heli_main("run", "--resume", "sw", cwd=tmp_path)
    assert done.returncode == 2
    line = one_line(done.stderr)
    assert line.startswith(f"heli: error: --resume: {sweep / 'multirun.yaml'}: has no ") and "cut short" in line
    assert tree(sweep) == before, "the refused resume changed the sweep"


def test_a_resume_refuses_a_multirun_yaml_it_cannot_read(made, tmp_path):
    sweep = copy(made, "sw", tmp_path / "sw")
    pipe = fifo(sweep / "multirun.yaml")
    done = bounded("run", "--resume", "sw", cwd=tmp_path, fifos=[pipe])
    assert done.returncode == 2
    assert one_line(done.stderr) == (f"heli: error: --resume: {sweep / 'multirun.yaml'}: not a regular file (a FIFO); "
                                     "the sweep cannot be resumed from it")


def test_a_resume_never_writes_through_a_symlinked_job_folder(made, tmp_path):
    sweep = copy(made, "sw", tmp_path / "sw")
    job = next(sweep.glob("1_*"))
    elsewhere = tmp_path / "elsewhere"
    shutil.move(job, elsewhere)
    (elsewhere / "metrics.json").unlink()  # unfinished: a resume runs it again
    job.symlink_to(elsewhere, target_is_directory=True)
    before = tree(elsewhere)
    done = heli_main("run", "--resume", "sw", cwd=tmp_path)
    assert tree(elsewhere) == before and not (elsewhere / "metrics.json").exists(), "the resume wrote through the link"
    assert done.returncode == 2
    assert one_line(done.stderr) == (f"heli: error: --resume: {job} is a symlink (to {elsewhere}): a resume writes only "
                                     "into real folders inside the sweep; remove the link, or resume a copy of the sweep")


def test_a_resume_never_writes_through_a_symlinked_record(made, tmp_path):
    sweep = copy(made, "sw", tmp_path / "sw")
    record = next(sweep.glob("1_*")) / "metrics.json"
    outside = tmp_path / "notes.json"
    outside.write_text("[1]")  # a corrupt record: a resume runs the job again and writes metrics.json
    record.unlink()
    record.symlink_to(outside)
    done = heli_main("run", "--resume", "sw", cwd=tmp_path)
    assert outside.read_text() == "[1]", "the resume wrote through the link"
    assert done.returncode == 2 and f"--resume: {record} is a symlink (to {outside})" in one_line(done.stderr)


def test_view_takes_a_fifo_at_the_comparison_for_no_comparison(made, tmp_path):
    """``heli view SWEEP`` reuses the sweep's comparison.rrd only when it is a Rerun file: a FIFO is read as none."""
    from heli_cli.cli.view import Recording, comparison_for

    sweep = copy(made, "sw", tmp_path / "sw")
    pipe = fifo(sweep / "comparison.rrd")
    jobs = sorted(p for p in sweep.iterdir() if p.is_dir())
    overlay = bounded_call(comparison_for, [Recording(j / "recording.rrd", j.name) for j in jobs], [sweep], fifos=[pipe])
    try:
        assert overlay.parent != sweep and overlay.stat().st_size > 0, "the overlay goes beside, not onto the FIFO"
    finally:
        shutil.rmtree(overlay.parent)
