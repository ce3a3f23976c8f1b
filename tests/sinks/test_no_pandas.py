"""A recording is encoded without importing pandas (``sinks/no_pandas.py``), and pandas works afterwards."""

from __future__ import annotations

import subprocess
import sys

WITHOUT_PANDAS = """
import sys, threading
import numpy as np
import pyarrow as pa
from heli_cli.sinks.no_pandas import without_pandas

with without_pandas():
    pa.scalar("a name"), pa.array([1, 2, 3], type=pa.uint8()), pa.array(np.arange(3.0))
    try:
        import pandas
        print("BLOCKED False")
    except ImportError:
        print("BLOCKED True")
print("IMPORTED", "pandas" in sys.modules)
frame = pa.table({"a": np.arange(3.0)}).to_pandas()  # an API that needs pandas imports it afterwards
import pandas as pd
print("FRAME", type(frame) is pd.DataFrame)
print("CATEGORICAL", pa.array(pd.Series(pd.Categorical(["a", "b", "a"]))).type)
del sys.modules["pandas"]  # (only to see that another thread imports it inside the block)
seen = []
with without_pandas():
    try:
        import pandas
        print("STILL_BLOCKED_HERE False")
    except ImportError:
        print("STILL_BLOCKED_HERE True")
    other = threading.Thread(target=lambda: seen.append(__import__("pandas").__name__))
    other.start()
    other.join(30)
    print("OTHER_THREAD", seen == ["pandas"])
print("FINDER_LEFT", any(getattr(f, "__name__", "") == "_NoPandas" for f in sys.meta_path))
"""


def test_a_recording_is_written_without_pandas_and_pandas_works_afterwards():
    out = subprocess.run([sys.executable, "-c", WITHOUT_PANDAS], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = dict(line.split(" ", 1) for line in out.stdout.splitlines())
    assert {key: lines[key] for key in ("BLOCKED", "IMPORTED", "FRAME", "CATEGORICAL")} == {"BLOCKED": "True", "IMPORTED": "False", "FRAME": "True",
                     "CATEGORICAL": "dictionary<values=large_string, indices=int8, ordered=0>"}


def test_only_the_thread_that_encodes_is_blocked():
    out = subprocess.run([sys.executable, "-c", WITHOUT_PANDAS], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = dict(line.split(" ", 1) for line in out.stdout.splitlines())
    assert (lines["STILL_BLOCKED_HERE"], lines["OTHER_THREAD"], lines["FINDER_LEFT"]) == ("True", "True", "False")
