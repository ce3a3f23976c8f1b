"""Loading the compiled kernel from numba's disk cache without numba's compiler registries.

numba's ``Cache.load_overload`` refreshes the target context before it reads the
cache. The first refresh in a process imports and installs every lowering
registry numba has (``numba.np.arraymath``, ``numba.np.linalg`` and some thirty
more; ``arraymath`` imports scipy.linalg's BLAS bindings to see whether ``np.dot``
can work): a large share of a cached ``heli run``'s start, and work that only compiling
needs. Loading a cached function needs numba's runtime (NRT) initialised and
nothing else: its object code goes into the JIT and its wrapper is called.

Nothing else changes. When the cache misses, numba compiles, and its compiler
refreshes the context itself (``numba.core.compiler.CompilerBase``), as does a
lowering lookup that finds nothing (``BaseContext.get_function``), so any code
that compiles later in the process gets the full context. The cached machine
code is the same bytes either way.
"""

from __future__ import annotations

from numba.core.caching import FunctionCache
from numba.core.runtime import rtsys


class LoadOnlyCache(FunctionCache):
    """numba's ``FunctionCache`` whose load initialises the runtime instead of refreshing the whole context."""

    def load_overload(self, sig, target_context):
        rtsys.initialize(target_context)  # what the cached code calls into (NRT_*); safe to call repeatedly
        with self._guard_against_spurious_io_errors():
            return self._load_overload(sig, target_context)


def load_without_registries(dispatcher) -> bool:
    """Make ``dispatcher`` (an ``njit(cache=True)`` function) load as ``LoadOnlyCache`` does; False if it cannot.

    It cannot when numba's cache is not the class this was written against (a
    numba that moved these internals): then numba's own load stays in place.
    """
    cache = getattr(dispatcher, "_cache", None)
    if type(cache) is not FunctionCache or not all(
            hasattr(cache, name) for name in ("_load_overload", "_guard_against_spurious_io_errors")):
        return False
    cache.__class__ = LoadOnlyCache
    return True
