"""A corrupted compiled-kernel cache is detected, repaired and reported, never a failed run (defect 8).

The runs use a temporary numba cache (NUMBA_CACHE_DIR) in a subprocess, so the
real cache in heli_cli/sim/__pycache__ is never touched. Two subprocess runs:
the first compiles into the empty cache, the second meets it corrupted.
"""

import json
import os
import subprocess
import sys

import pytest

import pandas as pd


def _heli_run(run_dir, cache_dir):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    args = [sys.executable, "-m", "heli_cli", "run", "case=1", "sim.T=0.05", "rerun.enabled=false",
            "output.summary=false", f"hydra.run.dir={run_dir}"]
    return subprocess.run(args, env=env, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_a_corrupted_kernel_cache_is_rebuilt_and_the_run_succeeds(tmp_path):
    cache = tmp_path / "numba-cache"
    first = _heli_run(tmp_path / "a", cache)
    assert first.returncode == 0, first.stderr
    data_files = sorted(cache.rglob("compiled.*.nbc"))
    index_files = sorted(cache.rglob("compiled.rk4_chunk-*.nbi"))
    assert data_files and index_files
    sizes = {}
    for path in data_files:  # truncated, as by an interrupted copy or a full disk
        blob = path.read_bytes()
        path.write_bytes(blob[: len(blob) // 2])
        sizes[path] = len(blob) // 2
    index_files[0].write_bytes(b"garbage\n")

    second = _heli_run(tmp_path / "b", cache)
    assert second.returncode == 0, second.stderr
    assert "heli: warning: compiled-kernel cache could not be loaded" in second.stderr
    assert "Traceback" not in second.stderr
    payload = json.loads((tmp_path / "b" / "metrics.json").read_text())
    assert payload["status"] == "ok" and payload["error"] is None
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "a" / "timeseries.parquet"),
                                  pd.read_parquet(tmp_path / "b" / "timeseries.parquet"), check_exact=True)
    # the cache was written again in full: a third process would load it
    assert index_files[0].read_bytes() != b"garbage\n"
    for path, truncated in sizes.items():
        assert path.stat().st_size > truncated, path.name


def test_a_half_imported_kernel_module_has_no_cache_notes_for_this_job(monkeypatch):
    """Another thread may be importing the kernel while a job is written: its notes are then not the job's."""
    import types

    from heli_cli.launch.job import _cache_warnings

    monkeypatch.setitem(sys.modules, "heli_cli.sim.compiled", types.ModuleType("heli_cli.sim.compiled"))
    assert _cache_warnings() == []
    done = types.ModuleType("heli_cli.sim.compiled")
    done.cache_warnings = lambda: ["kernel cache rebuilt"]
    monkeypatch.setitem(sys.modules, "heli_cli.sim.compiled", done)
    assert _cache_warnings() == ["kernel cache rebuilt"]
