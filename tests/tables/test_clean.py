"""``heli clean``: only heli's files of finished runs, only inside PATH, never under a running heli.

One real sweep (three 0.05 s jobs) is made once and copied per test; a failed or
unfinished job is made from a copy by writing its metrics.json as heli does
(status error / interrupted) or removing it (a job that has not finished).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from heli_cli.cli.app import app
from heli_cli.sinks.files import write_json
from heli_cli.sinks.run_folder import read_payload

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)

RUNNER = CliRunner()


def heli(*args: str):
    return RUNNER.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def made_sweep(tmp_path_factory):
    base = tmp_path_factory.mktemp("clean_sweep")
    with contextlib.chdir(base):
        result = heli("run", "-m", "disturbance.scale=0.5,0.75,1", "sim.T=0.05", f"hydra.sweep.dir={base / 'sw'}")
    assert result.exit_code == 0, result.output
    return base / "sw"


@pytest.fixture
def sweep(made_sweep, tmp_path):
    copy = tmp_path / "outputs" / "sw"
    shutil.copytree(made_sweep, copy, symlinks=True)
    return copy


def jobs(sweep: Path) -> list[Path]:
    return sorted(p for p in sweep.iterdir() if p.is_dir() and not p.name.startswith("."))


def tree(*roots: Path) -> dict:
    """Every entry under ``roots`` (links not followed): path -> (is link, size, mtime)."""
    out = {}
    for root in roots:
        for here, dirs, files in os.walk(root):
            for name in dirs + files:
                p = Path(here) / name
                st = os.lstat(p)
                out[str(p)] = (p.is_symlink(), st.st_size, st.st_mtime_ns)
    return out


def set_status(job: Path, status: str) -> None:
    payload = read_payload(job / "metrics.json")
    payload.update(status=status, error="RuntimeError: boom" if status == "error" else None)
    write_json(job / "metrics.json", payload)


def total_bytes(output: str) -> int:
    return int(re.search(r"\((\d+) bytes\)", output).group(1))


def test_dry_run_lists_the_recordings_and_their_bytes_and_changes_nothing(sweep):
    before = tree(sweep)
    result = heli("clean", sweep, "--recordings", "--dry-run")
    assert result.exit_code == 0, result.output
    recordings = [j / "recording.rrd" for j in jobs(sweep)]
    assert len(recordings) == 3 and all(r.is_file() for r in recordings)
    listed = [line for line in result.output.splitlines() if "(recording)" in line]
    assert len(listed) == 3 and all(any(r.parent.name in line for r in recordings) for line in listed)
    assert total_bytes(result.output) == sum(os.path.getsize(r) for r in recordings)
    assert "would remove 3 file(s)" in result.output
    assert tree(sweep) == before


def test_recordings_and_time_series_go_metrics_and_snapshots_stay(sweep):
    table_before = pd.read_parquet(sweep / "metrics.parquet")
    expected = sum(os.path.getsize(j / n) for j in jobs(sweep) for n in ("recording.rrd", "timeseries.parquet"))
    result = heli("clean", sweep, "--recordings", "--timeseries", "--yes")
    assert result.exit_code == 0, result.output
    assert total_bytes(result.output) == expected
    for job in jobs(sweep):
        assert sorted(p.name for p in job.iterdir()) == [".hydra", "metrics.json"]
        assert sorted(p.name for p in (job / ".hydra").iterdir()) == ["config.yaml", "hydra.yaml", "overrides.yaml"]
    pd.testing.assert_frame_equal(pd.read_parquet(sweep / "metrics.parquet"), table_before)  # not rewritten
    again = heli("clean", sweep, "--recordings", "--timeseries", "--yes")
    assert again.exit_code == 0 and "nothing to remove" in again.output


def test_without_yes_and_without_a_terminal_nothing_is_removed(sweep):
    before = tree(sweep)
    result = heli("clean", sweep, "--recordings")
    assert result.exit_code == 2
    assert "--yes" in result.output and "nothing removed" in result.output
    assert tree(sweep) == before


def test_declining_the_prompt_removes_nothing_and_is_no_error(sweep, monkeypatch):
    import io
    import sys

    from in_process import heli_main

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stdin", Terminal("n\n"))
    before = tree(sweep)
    done = heli_main("clean", str(sweep), "--recordings")
    assert done.returncode == 0, done.stderr
    assert done.stdout.rstrip().endswith("nothing removed") and "error" not in done.stderr
    assert tree(sweep) == before


def test_symlinks_out_of_path_are_neither_followed_nor_removed(sweep, tmp_path):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    shutil.copytree(jobs(sweep)[1], outside / "job")  # a finished run outside PATH
    (outside / "precious.rrd").write_bytes(b"not heli's")
    first = jobs(sweep)[0]
    (first / "recording.rrd").unlink()
    (first / "recording.rrd").symlink_to(outside / "precious.rrd")
    (sweep / "linked_job").symlink_to(outside / "job", target_is_directory=True)
    before_outside = tree(outside)
    result = heli("clean", sweep, "--recordings", "--timeseries", "--failed", "--yes")
    assert result.exit_code == 0, result.output
    assert tree(outside) == before_outside
    assert (first / "recording.rrd").is_symlink() and (outside / "precious.rrd").read_bytes() == b"not heli's"
    assert not (first / "timeseries.parquet").exists()  # the job's own regular file went
    assert (sweep / "linked_job").is_symlink()


def test_path_that_is_a_symlink_into_a_folder_stays_inside_it(sweep, tmp_path):
    link = tmp_path / "link"
    link.symlink_to(jobs(sweep)[0], target_is_directory=True)
    result = heli("clean", link, "--recordings", "--yes")
    assert result.exit_code == 0, result.output
    assert not (jobs(sweep)[0] / "recording.rrd").exists()
    assert all((j / "recording.rrd").is_file() for j in jobs(sweep)[1:])


def test_an_unfinished_job_is_left_alone(sweep):
    running = jobs(sweep)[2]
    (running / "metrics.json").unlink()  # as while it runs, or after a kill
    result = heli("clean", sweep, "--recordings", "--failed", "--yes")
    assert result.exit_code == 0, result.output
    assert (running / "recording.rrd").is_file() and (running / ".hydra").is_dir()
    assert "not finished" in result.output
    assert not any((j / "recording.rrd").exists() for j in jobs(sweep)[:2])


def test_a_sweep_held_by_a_running_heli_is_refused_even_in_a_dry_run(sweep):
    from heli_cli.sinks.folders import claim

    before = tree(sweep)
    held = claim(sweep, "hydra.sweep.dir", sweep_marker="multirun.yaml", resume=True)  # as heli run --resume holds it
    try:
        for extra in ("--dry-run", "--yes"):
            result = heli("clean", sweep.parent, "--recordings", extra)
            assert result.exit_code == 2, result.output
            assert "being written by a running heli process" in result.output and "nothing removed" in result.output
        job_only = heli("clean", jobs(sweep)[0], "--recordings", "--yes")  # PATH inside the held sweep
        assert job_only.exit_code == 2
    finally:
        held.release()
    assert tree(sweep) == before
    assert heli("clean", sweep, "--recordings", "--yes").exit_code == 0


def test_failed_runs_are_pruned_and_the_sweep_table_rebuilt(sweep):
    first, second, third = jobs(sweep)
    set_status(first, "error")
    set_status(second, "interrupted")
    set_status(third, "diverged")  # a result of the experiment, not a failure
    result = heli("clean", sweep, "--failed", "--yes")
    assert result.exit_code == 0, result.output
    assert not first.exists() and not second.exists()
    assert (third / "metrics.json").is_file() and (third / "recording.rrd").is_file()
    assert (sweep / "multirun.yaml").is_file()
    table = pd.read_csv(sweep / "metrics.csv")
    assert table.sort_values("job")["status"].tolist() == ["missing", "missing", "diverged"]


def test_a_failed_run_holding_a_file_heli_did_not_write_is_kept_whole(sweep):
    first = jobs(sweep)[0]
    set_status(first, "error")
    (first / "notes.txt").write_text("mine")
    before = tree(first)
    result = heli("clean", sweep, "--failed", "--yes")
    assert result.exit_code == 0
    assert tree(first) == before
    assert "notes.txt, which heli did not write" in result.output


@pytest.mark.parametrize("args, message", [
    (["--dry-run"], "--recordings, --timeseries and/or --failed"),
    (["--recordings", "--dry-run", "--path-missing"], "no such folder"),
])
def test_bad_input_is_one_line_and_exit_2(sweep, args, message):
    target = sweep.parent / "nope" if "--path-missing" in args else sweep
    result = heli("clean", target, *[a for a in args if a != "--path-missing"])
    assert result.exit_code == 2 and message in result.output
    assert result.output.count("\n") == 1 and "Traceback" not in result.output
