"""`heli run` imports what the run needs and no more (issue 15, item 5): behaviour, not timing.

(numba itself imports scipy.linalg's BLAS bindings when the kernel loads; that is not heli's choice.)
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd

PROBE = """
import atexit, sys
atexit.register(lambda: print("LOADED", *sorted(m for m in ("pandas", "rerun", "matplotlib", "scipy.integrate")
                                                if m in sys.modules)))
from heli_cli.cli.app import app
app({args})
"""


def loaded(tmp_path, *args: str) -> set[str]:
    code = PROBE.format(args=repr(["run", *args, "output.summary=false"]))
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    line = next(line for line in out.stdout.splitlines() if line.startswith("LOADED"))
    assert "metrics.json" in {p.name for p in tmp_path.glob("outputs/runs/*/*/*")}, out.stderr
    return set(line.split()[1:])


def test_a_run_without_recording_imports_neither_pandas_nor_rerun(tmp_path):
    assert loaded(tmp_path, "case=1", "sim.T=0.1", "rerun.enabled=false") == set()


def test_a_recording_brings_rerun_and_no_solver_or_plotting(tmp_path):
    # pandas may come with it: pyarrow imports it when rerun hands it numpy columns
    assert loaded(tmp_path, "case=1", "sim.T=0.1") - {"pandas"} == {"rerun"}


def test_the_arrow_table_is_the_pandas_frame(tmp_path):
    from heli_cli.api import simulate
    from heli_cli.sinks.files import write_parquet

    traj, _ = simulate("case=1", "sim.T=0.2")
    write_parquet(tmp_path / "a.parquet", traj.to_arrow())
    back = pd.read_parquet(tmp_path / "a.parquet")
    pd.testing.assert_frame_equal(back, traj.to_pandas())
