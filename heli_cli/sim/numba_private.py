"""heli's reach beneath numba's documented behaviour: the cached kernel loaded without the compiler's registries,
and the names of its cache files.

Why: numba's disk cache, loading a compiled function, first refreshes the
target context. The first refresh in a process imports and installs every
lowering registry numba has (``numba.np.arraymath``, ``numba.np.linalg`` and
some thirty more; ``arraymath`` imports scipy.linalg's BLAS bindings to see
whether ``np.dot`` can work): work that only compiling needs, and a large share
of a cached ``heli run``'s start (``benchmarks/bench_kernel_load.py`` prints the
gain; benchmarks/RESULTS.md has the figures). Loading a cached function needs
numba's runtime (NRT) initialised and nothing else: its object code goes into
the JIT and its wrapper is called.

How, with numba's public names only: ``load_cached`` compiles the dispatcher
for the types of its call's arguments (``Dispatcher.typeof_pyval``, then
``Dispatcher.compile``, the two steps of a first call) while the dispatcher's
target context (``Dispatcher.targetctx``) has its ``refresh`` shadowed, once, by
the runtime's initialisation. The shadow acts once, in the loading thread only,
and is removed in every case when the load ends: a compilation in another thread
meanwhile, and the loading thread's own compiler after a miss, get the full
refresh, so any code compiled in the process gets the full context. heli's loads
take one lock of heli's own, so two of them never share a shadow. The cached
machine code is the same bytes either way.

What it relies on, checked against numba ``CHECKED_NUMBA`` (the pin in
pyproject.toml) by tests/sim/test_numba_private.py: that numba's cache load
calls ``target_context.refresh()`` before it reads the cache, and that the
compiler refreshes before it compiles. Outside that numba range the load is
numba's own.

The names of a function's files in numba's disk cache (``cache_file_names``:
``compiled`` tells from them whether the kernel is cached, and removes a damaged
cache) follow numba's internal cache module (``numba.core.caching``); the same
tests check them against the files numba wrote.
"""

from __future__ import annotations

import os
import re
import sys
import threading

import numba
from numba.core.runtime import rtsys

#: Held by each ``load_cached``: one shadowed refresh at a time on numba's shared target context.
_LOADING = threading.Lock()
#: The numba releases this module was checked against: (lowest, first one not checked), as pinned in pyproject.toml.
CHECKED_NUMBA = ((0, 60), (0, 69))


def numba_is_checked(version: str = numba.__version__) -> bool:
    """Whether ``version`` (e.g. ``"0.68.1"``) lies in ``CHECKED_NUMBA``."""
    major_minor = tuple(int(part) for part in version.split(".")[:2])
    low, high = CHECKED_NUMBA
    return low <= major_minor < high


def load_cached(dispatcher, args: tuple) -> bool:
    """Compile ``dispatcher`` (an ``njit(cache=True)`` function) for ``args`` as its call would, a load from numba's
    disk cache skipping the context's first refresh; False (and nothing done) where the call is left to numba.

    Left to numba: outside ``CHECKED_NUMBA``, and a dispatcher without a disk cache (no ``stats.cache_path``).
    """
    if not numba_is_checked() or dispatcher.stats.cache_path is None:
        return False
    context = dispatcher.targetctx
    loader = threading.get_ident()
    shadowed = [True]  # until the load's own refresh

    def initialise_runtime_instead() -> None:
        if shadowed[0] and threading.get_ident() == loader:
            shadowed[0] = False
            rtsys.initialize(context)  # what the cached code calls into (NRT_*); safe to call repeatedly
        else:  # another thread's compilation, or this one's after a miss: the full refresh
            type(context).refresh(context)

    with _LOADING:
        signature = tuple(dispatcher.typeof_pyval(arg) for arg in args)
        context.refresh = initialise_runtime_instead
        try:
            dispatcher.compile(signature)
        finally:
            vars(context).pop("refresh", None)
    return True


def uncached_copy(dispatcher):
    """A new dispatcher of ``dispatcher``'s function with its options (``targetoptions``, ``locals``), without numba's
    disk cache: it neither loads nor saves one, and compiles on its first call."""
    return numba.jit(locals=dict(dispatcher.locals), **dispatcher.targetoptions)(dispatcher.py_func)


def cache_file_names(dispatcher) -> tuple[str, re.Pattern]:
    """The name of numba's index file for ``dispatcher`` and the pattern of its data files' names.

    numba's layout (its internal ``numba.core.caching``): one index
    ``<module>.<qualname>-<first line>.py<major><minor><abiflags>.nbi`` per
    function, one ``<same>.<k>.nbc`` per compiled signature, in the folder that
    ``dispatcher.stats.cache_path`` names.
    """
    code = dispatcher.py_func.__code__
    module = os.path.splitext(os.path.basename(code.co_filename))[0]
    qualname = dispatcher.py_func.__qualname__.replace("<", "").replace(">", "")
    base = f"{module}.{qualname}-{code.co_firstlineno}.py{sys.version_info[0]}{sys.version_info[1]}{sys.abiflags}"
    return f"{base}.nbi", re.compile(re.escape(base) + r"\.\d+\.nbc")
