"""`heli run` imports what the run needs and no more (issue 15, item 5): behaviour, not timing."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

#: the module's fixtures are made once: all its tests on one xdist worker (pyproject: --dist loadgroup)
pytestmark = pytest.mark.xdist_group(__name__)

#: Modules a run may not need: numba's compiler registries (and scipy.linalg, which their BLAS check
#: imports) are needed only to compile, and a cached kernel loads without them (sim/numba_private.py);
#: pydantic, which typer 0.29 and later parse every option through (pyproject.toml pins typer below it).
WATCHED = ("pandas", "rerun", "matplotlib", "scipy.integrate", "scipy.linalg", "numba.np.arraymath", "pydantic")

PROBE = """
import atexit, sys
atexit.register(lambda: print("LOADED", *sorted(m for m in {watched!r} if m in sys.modules)))
sys.argv = ["heli", *{args}]
from heli_cli.sinks import recording_worker
recording_worker.spare_core = lambda: {spare}  # whether a core is idle for the recording's worker process
from heli_cli.cli.app import main
main()
"""


def loaded(tmp_path, *args: str, spare_core: bool = True) -> set[str]:
    code = PROBE.format(watched=WATCHED, args=repr(["run", *args, "output.summary=false"]), spare=spare_core)
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    line = next((line for line in out.stdout.splitlines() if line.startswith("LOADED")), None)
    assert line is not None, out.stderr
    assert "metrics.json" in {p.name for p in tmp_path.glob("outputs/runs/*/*/*")}, out.stderr
    return set(line.split()[1:])


@pytest.fixture(scope="module")
def warm_kernel(tmp_path_factory) -> None:
    """One short run, so that the kernel is in numba's disk cache (a cold cache compiles: that needs the registries).

    In this process (tests/in_process.py): it writes the same cache files as a subprocess would, and costs nothing
    where this worker already ran the kernel."""
    from in_process import heli_main

    done = heli_main("run", "case=1", "sim.T=0.05", "rerun.enabled=false", "output.summary=false",
                     cwd=tmp_path_factory.mktemp("warm"))
    assert done.returncode == 0, done.stderr


def test_a_run_without_recording_imports_neither_pandas_nor_rerun_nor_numbas_compiler(tmp_path, warm_kernel):
    assert loaded(tmp_path, "case=1", "sim.T=0.1", "rerun.enabled=false") == set()


@pytest.mark.parametrize("spare_core, brought", [(True, set()), (False, {"rerun"})])
def test_a_recording_brings_rerun_only_where_no_worker_imports_it_and_never_pandas_solver_or_plotting(
        tmp_path, warm_kernel, spare_core, brought):
    # a spare core: the worker started at the run's start imports rerun and encodes (sinks/recording_worker.py);
    # none: this process does, still without pandas (sinks/no_pandas.py)
    assert loaded(tmp_path, "case=1", "sim.T=0.1", spare_core=spare_core) == brought


def test_the_arrow_table_is_the_pandas_frame(tmp_path):
    from heli_cli.api import simulate
    from heli_cli.sinks.files import write_parquet

    traj, _ = simulate("case=1", "sim.T=0.2")
    write_parquet(tmp_path / "a.parquet", traj.to_arrow())
    back = pd.read_parquet(tmp_path / "a.parquet")
    pd.testing.assert_frame_equal(back, traj.to_pandas())


COMPILE_AFTER_LOAD = """
import math, sys
import numpy as np
from heli_cli.api import simulate
traj, _ = simulate("case=1", "sim.T=0.1")
print("REGISTRIES", "numba.np.arraymath" in sys.modules)
from numba import njit

@njit
def fresh(a):  # needs the lowering registries a cached load skipped (ufuncs, reductions, math)
    return np.tanh(a).sum() + math.exp(a[0])

a = np.linspace(-2.0, 2.0, 7)
print("FRESH", fresh(a) == np.tanh(a).sum() + math.exp(a[0]))
"""


def test_numba_compiles_new_code_after_a_kernel_loaded_without_registries(tmp_path, warm_kernel):
    out = subprocess.run([sys.executable, "-c", COMPILE_AFTER_LOAD], cwd=tmp_path, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert "REGISTRIES False" in out.stdout and "FRESH True" in out.stdout, out.stdout + out.stderr


def test_heli_run_fails_in_one_line_with_exit_2(tmp_path):
    out = subprocess.run([sys.executable, "-m", "heli_cli", "run", "case=7"], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 2 and out.stderr == "heli: error: case=7: unknown option; allowed: 1, 2, 3\n"
    assert not (tmp_path / "outputs").exists()


def test_a_lazily_stored_schema_loads_as_hydra_would_have_stored_it():
    from dataclasses import dataclass

    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf, ValidationError

    from heli_cli.config.schema import _BUILT, SchemaEntry, store_schema

    @dataclass
    class Probe:
        gain: float = 1.5
        name: str = "x"

    store_schema("probe", Probe, group="startup_test/sub")
    cs = ConfigStore.instance()
    entry = cs.repo["startup_test"]["sub"]["probe.yaml"]
    assert isinstance(entry, SchemaEntry) and Probe not in _BUILT  # nothing built before a load
    first = cs.load("startup_test/sub/probe.yaml")
    assert first.name == "probe.yaml" and first.group == "startup_test/sub"
    assert OmegaConf.to_yaml(first.node) == OmegaConf.to_yaml(OmegaConf.structured(Probe))
    first.node.gain = 3.0
    with pytest.raises(ValidationError):  # still typed by the dataclass
        first.node.gain = "fast"
    second = cs.load("startup_test/sub/probe.yaml")
    assert second.node.gain == 1.5 and second.node is not first.node  # loads are independent copies
    assert cs.list("startup_test/sub") == ["probe.yaml"]
    store_schema("probe", Probe, group="startup_test/sub")  # stored again (register does it at every check)
    built = _BUILT[Probe]
    assert cs.load("startup_test/sub/probe.yaml").node.gain == 1.5 and _BUILT[Probe] is built  # built once a process
    del cs.repo["startup_test"]


def test_a_composition_builds_no_schema_a_previous_one_built():
    """Hydra deep-copies the whole ConfigStore for every composition and ``register`` stores fresh entries: a
    config kept in the entry was built again each time (~13 % of a composition)."""
    from omegaconf import OmegaConf

    from heli_cli.config.compose import compose_config

    built = []
    original = OmegaConf.structured
    compose_config('case="2"')
    try:
        OmegaConf.structured = lambda *a, **k: built.append(a) or original(*a, **k)
        cfg = compose_config('case="2"', "sim.T=5")
    finally:
        OmegaConf.structured = original
    assert built == [] and cfg.sim.T == 5
