"""A recording encoded without importing pandas: the one import blocker heli keeps, for its speed.

pyarrow imports pandas when it first converts Python objects (every Rerun
blueprint component, the metadata values), only to see whether they are pandas
objects or pandas' missing values. A recording hands it lists, strings and
numpy arrays only, so its bytes are the same without pandas, and pandas is a
slow import (with the garbage collections its objects bring) that would be a
large share of a recorded ``heli run``'s time: ``benchmarks/bench_run_tricks.py``
measures both ways side by side.

pyarrow takes a failed import as "no pandas" where pandas is optional and
tries again where it needs it (``to_pandas``, ``from_pandas``), so later pandas
work in the process is unchanged. Only the thread that encodes is blocked: another
thread (a job's heartbeat, a sweep's writer) imports pandas as usual meanwhile.
"""

from __future__ import annotations

import sys
import threading
from contextlib import contextmanager


class _NoPandas:
    """A meta-path finder under which ``import pandas`` fails in the threads of ``blocked``."""

    blocked: set[int] = set()

    @classmethod
    def find_spec(cls, name, path=None, target=None):
        if (name == "pandas" or name.startswith("pandas.")) and threading.get_ident() in cls.blocked:
            raise ImportError("heli writes this recording without pandas")
        return None


_LOCK = threading.Lock()  #: ``sys.meta_path`` and ``blocked`` change together


@contextmanager
def without_pandas():
    """``import pandas`` fails inside, in this thread, if this process has not imported pandas."""
    me = threading.get_ident()
    block = "pandas" not in sys.modules and me not in _NoPandas.blocked
    if block:
        with _LOCK:
            if not _NoPandas.blocked:
                sys.meta_path.insert(0, _NoPandas)
            _NoPandas.blocked.add(me)
    try:
        yield
    finally:
        if block:
            with _LOCK:
                _NoPandas.blocked.discard(me)
                if not _NoPandas.blocked:
                    sys.meta_path.remove(_NoPandas)
