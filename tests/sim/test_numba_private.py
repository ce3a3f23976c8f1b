"""heli_cli/sim/numba_private.py: the numba it was checked against, the private names it uses, what it does.

These fail loudly when the installed numba moves what the load-only cache relies on; the
cache-file names heli computes from numba's layout (compiled.cache_file_names) are checked
against the files numba wrote.
"""

from __future__ import annotations

import inspect
import os
import tomllib
import types

import numba
import numpy as np
import pytest
from numba.core.caching import Cache, FunctionCache

from paths import ROOT
from heli_cli.sim import numba_private
from heli_cli.sim.numba_private import (CHECKED_NUMBA, PRIVATE_CACHE_NAMES, LoadOnlyCache, load_without_registries,
                                        numba_is_checked, stop_disk_cache)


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


def test_numbas_cache_load_is_still_a_refresh_then_the_private_load():
    """``LoadOnlyCache.load_overload`` is numba's with its refresh replaced: numba's must still be that."""
    for name in PRIVATE_CACHE_NAMES:
        assert callable(getattr(FunctionCache, name, None)), f"numba's FunctionCache has no {name}"
    assert FunctionCache.load_overload is Cache.load_overload
    body = inspect.getsource(Cache.load_overload)
    assert "target_context.refresh()" in body
    assert "with self._guard_against_spurious_io_errors():" in body
    assert "return self._load_overload(sig, target_context)" in body


def test_only_an_njit_disk_cache_is_switched_to_the_load_only_cache():
    from numba import njit

    from heli_cli.sim import compiled

    assert type(compiled.rk4_chunk._cache) is LoadOnlyCache
    assert {type(d._cache) for d in compiled._kernel_dispatchers()} == {LoadOnlyCache}

    @njit  # no cache=True: numba's NullCache stays
    def uncached(x):
        return x + 1

    assert load_without_registries(uncached) is False and type(uncached._cache) is not LoadOnlyCache
    assert uncached(np.float64(1.0)) == 2.0


def test_outside_the_checked_numba_its_own_load_stays(monkeypatch):
    holder = types.SimpleNamespace(_cache=FunctionCache(test_the_checked_range_is_read_by_major_and_minor))
    monkeypatch.setattr(numba_private, "numba_is_checked", lambda: False)
    assert load_without_registries(holder) is False and type(holder._cache) is FunctionCache


def test_a_stopped_disk_cache_neither_loads_nor_saves():
    holder = types.SimpleNamespace(_cache=FunctionCache(test_the_checked_range_is_read_by_major_and_minor))
    assert stop_disk_cache(holder) is True
    assert holder._cache._enabled is False  # what numba's _load_overload and _save_overload test first
    assert stop_disk_cache(types.SimpleNamespace()) is False


def test_the_cache_files_heli_names_are_the_ones_numba_wrote(experiment_for):
    from heli_cli.sim import compiled

    exp = experiment_for('case="1"', "sim.T=0.01")
    compiled.simulate_compiled(exp.loop, exp.initial_state, exp.solver)
    standalone = {compiled.rk4_chunk, compiled.reduce_sample, compiled._fraction}  # the others are inlined
    assert standalone <= set(compiled._kernel_dispatchers())
    for dispatcher in standalone:
        folder = dispatcher.stats.cache_path
        index, data = compiled.cache_file_names(dispatcher)
        names = os.listdir(folder)
        assert index in names, (index, sorted(n for n in names if n.startswith("compiled.")))
        assert any(data.fullmatch(name) for name in names), data.pattern
    assert compiled.kernel_is_cached() is True
