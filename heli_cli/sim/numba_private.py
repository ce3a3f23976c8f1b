"""numba's private API, all of heli's use of it: the cached kernel loaded without numba's compiler registries.

Why: numba's ``FunctionCache.load_overload`` refreshes the target context
before it reads the cache. The first refresh in a process imports and installs
every lowering registry numba has (``numba.np.arraymath``, ``numba.np.linalg``
and some thirty more; ``arraymath`` imports scipy.linalg's BLAS bindings to see
whether ``np.dot`` can work): work that only compiling needs, and a large share
of a cached ``heli run``'s start (``benchmarks/bench_kernel_load.py`` prints the
gain; benchmarks/RESULTS.md has the figures). Loading a cached function needs
numba's runtime (NRT) initialised and nothing else: its object code goes into
the JIT and its wrapper is called.

Nothing else changes. When the cache misses, numba compiles, and its compiler
refreshes the context itself (``numba.core.compiler.CompilerBase``), as does a
lowering lookup that finds nothing (``BaseContext.get_function``), so any code
that compiles later in the process gets the full context. The cached machine
code is the same bytes either way.

The private names used, checked against numba ``CHECKED_NUMBA`` (the pin in
pyproject.toml) by tests/sim/test_numba_private.py:

- ``Dispatcher._cache``: an ``njit(cache=True)`` function's disk cache, a
  ``numba.core.caching.FunctionCache`` (numba has no public accessor);
- ``FunctionCache._load_overload`` and
  ``FunctionCache._guard_against_spurious_io_errors``: what
  ``FunctionCache.load_overload`` does after its ``target_context.refresh()``.

Outside that numba range, or where a dispatcher's cache is not that class,
numba's own load stays in place.
"""

from __future__ import annotations

import numba
from numba.core.caching import FunctionCache
from numba.core.runtime import rtsys

#: The numba releases this module was checked against: (lowest, first one not checked), as pinned in pyproject.toml.
CHECKED_NUMBA = ((0, 60), (0, 69))
#: The private names this module uses on ``FunctionCache``.
PRIVATE_CACHE_NAMES = ("_load_overload", "_guard_against_spurious_io_errors")


def numba_is_checked(version: str = numba.__version__) -> bool:
    """Whether ``version`` (e.g. ``"0.68.1"``) lies in ``CHECKED_NUMBA``."""
    major_minor = tuple(int(part) for part in version.split(".")[:2])
    low, high = CHECKED_NUMBA
    return low <= major_minor < high


class LoadOnlyCache(FunctionCache):
    """numba's ``FunctionCache`` whose load initialises the runtime instead of refreshing the whole context."""

    def load_overload(self, sig, target_context):
        rtsys.initialize(target_context)  # what the cached code calls into (NRT_*); safe to call repeatedly
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)


def _disk_cache(dispatcher):
    """The dispatcher's ``FunctionCache`` (``Dispatcher._cache``), or None when it is not one (numba moved it)."""
    cache = getattr(dispatcher, "_cache", None)
    return cache if isinstance(cache, FunctionCache) else None


def load_without_registries(dispatcher) -> bool:
    """Make ``dispatcher`` (an ``njit(cache=True)`` function) load as ``LoadOnlyCache`` does; False if it cannot.

    It cannot outside ``CHECKED_NUMBA`` or when numba's cache is not the class
    this was written against: then numba's own load stays in place.
    """
    cache = _disk_cache(dispatcher)
    if not numba_is_checked() or type(cache) is not FunctionCache or not all(
            hasattr(cache, name) for name in PRIVATE_CACHE_NAMES):
        return False
    cache.__class__ = LoadOnlyCache
    return True


def stop_disk_cache(dispatcher) -> bool:
    """Make ``dispatcher`` neither read nor write numba's disk cache from now on; False if it cannot."""
    cache = _disk_cache(dispatcher)
    if cache is None:
        return False
    cache.disable()  # the public method of numba's cache interface (``_Cache.disable``)
    return True
