"""heli's one reach beneath numba's documented behaviour: the cached kernel loaded without the compiler's registries.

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
the runtime's initialisation. The shadow removes itself when called, and in
every case when the load ends, and it stands only while this thread holds
numba's compiler lock (``numba.core.compiler_lock.global_compiler_lock``, which
every compilation takes): no other compilation can meet it. When the cache
misses, numba compiles, and its compiler refreshes the context itself (the
shadow is gone by then), so any code compiled in the process gets the full
context. The cached machine code is the same bytes either way.

What it relies on, checked against numba ``CHECKED_NUMBA`` (the pin in
pyproject.toml) by tests/sim/test_numba_private.py: that numba's cache load
calls ``target_context.refresh()`` before it reads the cache, and that the
compiler refreshes before it compiles. Outside that numba range the load is
numba's own.
"""

from __future__ import annotations

import numba
from numba.core.compiler_lock import global_compiler_lock
from numba.core.runtime import rtsys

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

    def initialise_runtime_instead() -> None:
        vars(context).pop("refresh", None)  # once: the compiler's own refresh, after a miss, is the full one
        rtsys.initialize(context)  # what the cached code calls into (NRT_*); safe to call repeatedly

    with global_compiler_lock:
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
