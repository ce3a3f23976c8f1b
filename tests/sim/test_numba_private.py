"""heli_cli/sim/numba_private.py: the numba it was checked against, what of numba's behaviour it relies on, what it does.

These fail loudly when the installed numba moves what the registry-free load relies on (tests may read numba's
private code; the package does not); the cache-file names heli computes from numba's layout
(numba_private.cache_file_names) are checked against the files numba wrote.
"""

from __future__ import annotations

import ast
import importlib.util
import inspect
import os
import subprocess
import sys
import textwrap
import tomllib

import numba
import numpy as np
import pytest
from numba.core.caching import FunctionCache
from numba.core.compiler import CompilerBase
from numba.core.cpu import CPUContext
from numba.core.dispatcher import Dispatcher

from paths import ROOT
from heli_cli.sim.numba_private import (CHECKED_NUMBA, cache_file_names, load_cached, numba_is_checked,
                                        uncached_copy)


def test_the_installed_numba_is_the_checked_one_and_pyproject_pins_that_range():
    (low_major, low_minor), (high_major, high_minor) = CHECKED_NUMBA
    pin = f"numba>={low_major}.{low_minor},<{high_major}.{high_minor}"
    dependencies = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    assert pin in [d.replace(" ", "") for d in dependencies], f"pyproject.toml must pin {pin} (numba_private.py)"
    assert numba_is_checked(), f"numba {numba.__version__} is outside {CHECKED_NUMBA}: check numba_private.py again"


@pytest.mark.parametrize("version, checked", [("0.59.1", False), ("0.60.0", True), ("0.68.1", True),
                                              ("0.69.0", False), ("1.0.0", False)])
def test_the_checked_range_is_read_by_major_and_minor(version, checked):
    assert numba_is_checked(version) is checked


def test_numba_still_refreshes_first_when_it_loads_and_again_when_it_compiles():
    """``load_cached`` relies on these: the cache load's first statement is the context's refresh (the one it
    shadows), a dispatcher loads with its ``targetctx``, and the compiler refreshes."""
    load = ast.parse(textwrap.dedent(inspect.getsource(FunctionCache.load_overload))).body[0]
    statements = [s for s in load.body if not (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant))]
    assert ast.unparse(statements[0]) == "target_context.refresh()", ast.unparse(load)
    compile_ = inspect.getsource(Dispatcher.compile)
    assert "self._cache.load_overload(sig, self.targetctx)" in compile_
    assert "targetctx.refresh()" in inspect.getsource(CompilerBase.__init__)
    assert "refresh" not in vars(CPUContext) or callable(vars(CPUContext)["refresh"])


PROBE = "from numba import njit\n\n\n@njit(cache=True)\ndef double(x):\n    return 2.0 * x\n"


def probe(tmp_path, name: str):
    """A fresh dispatcher of ``double`` in ``tmp_path/cache_probe.py``: its disk cache in tmp_path/__pycache__."""
    path = tmp_path / "cache_probe.py"
    if not path.exists():
        path.write_text(PROBE)
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.double


@pytest.fixture
def refreshes(monkeypatch):
    """The full refreshes of numba's CPU context made while the test runs: the name of each one's thread."""
    import threading

    made = []
    full = CPUContext.refresh

    def counted(self):
        made.append(threading.current_thread().name)
        return full(self)

    monkeypatch.setattr(CPUContext, "refresh", counted)
    return made


def test_a_cached_function_loads_without_a_refresh_and_a_miss_compiles_with_the_full_one(tmp_path, refreshes):
    first = probe(tmp_path, "cache_probe_a")
    assert load_cached(first, (np.float64(1.5),)) is True  # a miss: numba compiles, its compiler refreshes
    assert refreshes and sum(first.stats.cache_misses.values()) == 1
    assert "refresh" not in vars(first.targetctx)
    refreshes.clear()

    second = probe(tmp_path, "cache_probe_b")  # another process, as far as numba's cache is concerned
    assert load_cached(second, (np.float64(1.5),)) is True
    assert refreshes == [] and sum(second.stats.cache_hits.values()) == 1
    assert "refresh" not in vars(second.targetctx)
    assert second.signatures == first.signatures and second(np.float64(1.5)) == 3.0
    assert len(second.signatures) == 1  # the call found the loaded signature: nothing compiled again


def test_a_loaded_signature_or_a_function_without_disk_cache_is_left_to_numba(tmp_path, refreshes):
    from numba import njit

    @njit
    def uncached(x):
        return x + 1

    assert load_cached(uncached, (np.float64(1.0),)) is False and uncached.signatures == []
    loaded = probe(tmp_path, "cache_probe_c")
    assert load_cached(loaded, (np.float64(1.0),)) is True
    assert load_cached(loaded, (np.float64(2.0),)) is True and len(loaded.signatures) == 1
    assert "refresh" not in vars(loaded.targetctx)


def test_loads_from_threads_and_a_compile_beside_them_each_get_what_they_need(tmp_path, refreshes):
    """The shadowed refresh acts only in the loading thread: a compilation in another thread meanwhile gets the
    full refresh, and threads loading the same function at once load it once."""
    import threading

    from numba import njit

    probe(tmp_path, "cache_probe_t0")(np.float64(1.0))  # on disk
    loaded = probe(tmp_path, "cache_probe_t1")

    def fresh(x):
        return np.tanh(x) + 1.0

    compiled_beside = njit(fresh)
    start = threading.Barrier(5)
    results = []

    def load():
        start.wait(timeout=30)
        results.append(load_cached(loaded, (np.float64(1.0),)))

    def compile_():
        start.wait(timeout=30)
        results.append(compiled_beside(np.float64(0.5)) == np.tanh(0.5) + 1.0)

    refreshes.clear()
    threads = [threading.Thread(target=load, name=f"load{k}") for k in range(4)]
    threads.append(threading.Thread(target=compile_, name="compile"))
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=120)
    assert not any(thread.is_alive() for thread in threads)
    assert results == [True] * 5 and len(loaded.signatures) == 1 and sum(loaded.stats.cache_hits.values()) == 1
    assert "compile" in refreshes and not any(name.startswith("load") for name in refreshes)
    assert "refresh" not in vars(loaded.targetctx)


def test_outside_the_checked_numba_its_own_load_stays(tmp_path, monkeypatch):
    from heli_cli.sim import numba_private

    monkeypatch.setattr(numba_private, "numba_is_checked", lambda: False)
    dispatcher = probe(tmp_path, "cache_probe_d")
    assert load_cached(dispatcher, (np.float64(1.0),)) is False and dispatcher.signatures == []


def test_an_uncached_copy_has_the_options_and_no_disk_cache(tmp_path):
    from heli_cli.sim import compiled

    for original in compiled._kernel_dispatchers():
        copy = uncached_copy(original)
        assert copy.py_func is original.py_func and copy.targetoptions == original.targetoptions
        assert copy.stats.cache_path is None and original.stats.cache_path is not None
    cached = probe(tmp_path, "cache_probe_e")
    copy = uncached_copy(cached)
    assert copy(np.float64(2.0)) == 4.0
    assert not (tmp_path / "__pycache__").exists() or not any((tmp_path / "__pycache__").glob("*.nbi"))


UNREMOVABLE = """
import sys
from heli_cli.sim import compiled
def refuse():
    raise PermissionError("read-only")
compiled._remove_cache_files = refuse
from heli_cli.cli.app import main
folder = sys.argv[1]
for run in ("b", "c"):  # the second run in the same process: the kernel stays off the disk cache
    sys.argv = ["heli", "run", "case=1", "sim.T=0.05", "rerun.enabled=false", "output.summary=false",
                f"hydra.run.dir={folder}/{run}"]
    try:
        main()
    except SystemExit:
        pass
print("CACHED", compiled.kernel_is_cached(), len(compiled.rk4_chunk.signatures))
"""


@pytest.mark.slow
def test_a_broken_cache_that_cannot_be_removed_is_bypassed_and_left_as_it_is(tmp_path):
    """The kernel (and the functions it calls) compiled again without the disk cache, which stays untouched."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache")}
    run = [sys.executable, "-m", "heli_cli", "run", "case=1", "sim.T=0.05", "rerun.enabled=false",
           "output.summary=false", f"hydra.run.dir={tmp_path / 'a'}"]
    first = subprocess.run(run, env=env, capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    files = sorted((tmp_path / "numba-cache").rglob("compiled.*.nb[ic]"))
    assert files
    for path in files:
        path.write_bytes(b"garbage\n")
    second = subprocess.run([sys.executable, "-c", UNREMOVABLE, str(tmp_path)], env=env, capture_output=True,
                            text=True, timeout=600)
    assert second.returncode == 0, second.stderr
    assert second.stderr.count("compiling it again without the disk cache") == 1, second.stderr
    assert "Traceback" not in second.stderr
    for run in ("b", "c"):
        assert '"status": "ok"' in (tmp_path / run / "metrics.json").read_text()
    assert "CACHED True 1" in second.stdout
    assert sorted((tmp_path / "numba-cache").rglob("compiled.*.nb[ic]")) == files
    assert all(path.read_bytes() == b"garbage\n" for path in files)


def test_the_cache_files_heli_names_are_the_ones_numba_wrote(experiment_for):
    from heli_cli.sim import compiled

    exp = experiment_for('case="1"', "sim.T=0.01")
    compiled.simulate_compiled(exp.loop, exp.initial_state, exp.solver)
    standalone = {compiled.rk4_chunk, compiled.reduce_sample, compiled._fraction}  # the others are inlined
    assert standalone <= set(compiled._kernel_dispatchers())
    for dispatcher in standalone:
        folder = dispatcher.stats.cache_path
        index, data = cache_file_names(dispatcher)
        names = os.listdir(folder)
        assert index in names, (index, sorted(n for n in names if n.startswith("compiled.")))
        assert any(data.fullmatch(name) for name in names), data.pattern
    assert compiled.kernel_is_cached() is True
