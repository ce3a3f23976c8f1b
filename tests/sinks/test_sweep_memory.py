"""A sweep's memory does not grow with its length (issue 11, defect 15).

Before the fix every recording kept its Rerun streams alive in the process
(two native threads and the encoded data each, ~3 MB for a 5 s run), so a
260-job sweep in one process reached ~800 MB. The leak is native, invisible to
tracemalloc: it is caught here by the threads the streams keep and by the
resident set size. The full measurement is ``benchmarks/sweep_memory.py``.
"""

from __future__ import annotations

import ctypes
import os
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self")


def threads() -> int:
    return len(os.listdir("/proc/self/task"))


def live_mb() -> float:
    """Resident set size [MB] after glibc's malloc returns its free pages to the system (``malloc_trim``)."""
    ctypes.CDLL("libc.so.6").malloc_trim(0)
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_recordings_release_their_rerun_streams(tmp_path):
    """A leak grows the process in every batch of recordings; the allocator's slack does not.

    Even trimmed, the RSS holds what the allocator cannot give back: its arenas
    (one per thread that allocated, up to 8 per core) keep a high-water mark that
    depends on how threads were scheduled, which on a loaded machine read 15-23 MB
    for 15 recordings that leaked nothing. That is a one-off: so the check is the
    smallest growth of three batches, which a leak (~45 MB a batch) keeps large.
    """
    sys.path.insert(0, str(Path(__file__).parent))
    from test_rerun_sink import LIMITS, synthetic_trajectory

    from heli_cli.sinks.rerun_sink import write_recording

    traj = synthetic_trajectory(n=5000)  # ~2.8 MB recording: a leak of it shows in the RSS

    def record(n: int, name: str) -> None:
        for k in range(n):
            write_recording(tmp_path / f"{name}{k}.rrd", traj, overrides=[f"k={k}"], limits=LIMITS, bands=None)

    record(10, "warm")  # rerun's own threads and caches, and the allocator's arenas at their working size
    before_threads, sizes = threads(), [live_mb()]
    for batch in range(3):
        record(15, f"b{batch}_")
        sizes.append(live_mb())
    assert threads() <= before_threads + 1, "RecordingStreams left running (two threads each before the fix)"
    grown = min(b - a for a, b in zip(sizes, sizes[1:]))
    assert grown < 10, f"every batch of 15 recordings kept {grown:.0f} MB or more (~45 MB before the fix): {sizes}"


def test_comparison_recordings_release_their_streams(tmp_path):
    sys.path.insert(0, str(Path(__file__).parent))
    from test_rerun_sink import synthetic_trajectory

    from heli_cli.sinks.rerun_compare import write_comparison

    runs = [("a", synthetic_trajectory(n=51, seed=1)), ("b", synthetic_trajectory(n=51, seed=2))]
    write_comparison(tmp_path / "warm.rrd", runs)
    before = threads()
    for k in range(5):
        write_comparison(tmp_path / f"{k}.rrd", runs)
    assert threads() <= before + 1


def test_jobs_in_one_process_do_not_accumulate_streams(tmp_path):
    """Whole jobs (simulation, recording, Parquet, metrics.json), as a sweep's basic launcher runs them."""
    from heli_cli.config.compose import compose_config
    from heli_cli.launch.job import execute

    def job(k: int) -> None:
        overrides = [f"controller.rbf.seed={k}", "sim.T=0.2"]
        assert execute(compose_config(*overrides), tmp_path / str(k), overrides)["status"] == "ok"

    job(0)
    before = threads()
    for k in range(1, 9):
        job(k)
    assert threads() <= before + 1
    assert all((tmp_path / str(k) / "recording.rrd").is_file() for k in range(9))


@pytest.mark.slow
def test_a_sweep_in_one_process_keeps_nothing_per_job(tmp_path, monkeypatch):
    """Python heap kept between job 6 and job 16 of a basic-launcher sweep (after a full collection), by tracemalloc.

    Hydra's basic launcher keeps every JobReturn until the sweep ends, each with
    two deep-copied configs (~0.2 MB a job, ~2 MB over these 10 jobs before the
    fix; ~2 kB a job after it); ``hydra_app.RESULTS`` kept whole payloads (~3 kB a job).
    """
    from heap_per_job import sweep_heap_per_job

    code, traced = sweep_heap_per_job(monkeypatch, 4, [
        "-m", "controller.rbf.seed=range(0,16)", "sim.T=0.05", "rerun.enabled=false", "output.summary=false",
        f"hydra.sweep.dir={tmp_path / 'sweep'}"])
    assert code == 0 and len(traced) == 16
    grown = (traced[16] - traced[6]) / 2**20  # job 5 still makes first-time allocations
    assert grown < 0.5, f"{grown:.2f} MB kept by 10 jobs"



def test_recordings_share_one_blueprint_per_layout(tmp_path, monkeypatch):
    """Rerun keeps native memory for every blueprint object logged in a process (the views' fresh ids: ~12 KB
    each, invisible to tracemalloc), so one per recording made a 2000-job sweep grow by ~25 MB (issue 15
    item 6). Recordings with the same layout (limits, bands, measured) log one shared object."""
    sys.path.insert(0, str(Path(__file__).parent))
    from test_rerun_sink import LIMITS, synthetic_trajectory

    import heli_cli.sinks.rerun_layout as layout
    import heli_cli.sinks.rerun_sink as sink

    built = []
    original = layout.blueprint

    def blueprint(*args, **kwargs):
        built.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(layout, "blueprint", blueprint)
    monkeypatch.setattr(sink, "_BLUEPRINTS", {})
    traj = synthetic_trajectory(n=51)
    other = ([-10.0, -10.0], [10.0, 10.0])
    for k in range(12):
        sink.write_recording(tmp_path / f"{k}.rrd", traj, overrides=[f"k={k}"], limits=LIMITS if k % 2 else other)
    assert len(built) == 2 and {a[0] == LIMITS for a in built} == {True, False}
    assert all((tmp_path / f"{k}.rrd").stat().st_size > 0 for k in range(12))


POOL_PROBE = """
import sys
sys.argv = ["heli", "--help"]
from heli_cli.cli.app import main
try:
    main()
except SystemExit:
    pass
import pyarrow
print("POOL", pyarrow.default_memory_pool().backend_name)
"""


@pytest.mark.parametrize("given, expected", [(None, "system"), ("jemalloc", "jemalloc")])
def test_a_heli_process_gives_pyarrow_glibcs_allocator_unless_the_user_chose_one(given, expected):
    """mimalloc, pyarrow's default, kept memory per text column that grew a 2000-job sweep's peak (issue 15 item 6)."""
    import subprocess

    env = {k: v for k, v in os.environ.items() if k != "ARROW_DEFAULT_MEMORY_POOL"}
    if given:
        env["ARROW_DEFAULT_MEMORY_POOL"] = given
    out = subprocess.run([sys.executable, "-c", POOL_PROBE], env=env, capture_output=True, text=True, timeout=120)
    assert f"POOL {expected}" in out.stdout.splitlines(), out.stderr
