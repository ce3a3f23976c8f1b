"""The README's ``-n 2`` makes each module fixture that runs heli once: its module's tests share one worker.

Under pytest-xdist a module's tests spread over the workers, and a module fixture is made again in each
worker, and again whenever a worker comes back to the module after other tests. A module whose fixture
runs heli (a run, a sweep, a study) or simulates carries ``pytestmark = pytest.mark.xdist_group(...)``, and
pyproject's ``--dist loadgroup`` keeps a group on one worker.
"""

from __future__ import annotations

import ast
import shlex
import tomllib
from pathlib import Path

TESTS = Path(__file__).parent
#: Calls that make a module fixture costly: heli itself (in this process or through typer's runner) or a simulation.
COSTLY = {"heli_main", "heli", "invoke", "simulate", "build_experiment"}


def _called_names(node: ast.AST) -> set[str]:
    names = set()
    for call in (n for n in ast.walk(node) if isinstance(n, ast.Call)):
        func = call.func
        names.add(func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else "")
    return names


def _module_scoped(fn: ast.FunctionDef) -> bool:
    for deco in fn.decorator_list:
        if isinstance(deco, ast.Call) and any(k.arg == "scope" and getattr(k.value, "value", None) == "module"
                                              for k in deco.keywords):
            return True
    return False


def costly_module_fixtures(tree: ast.Module) -> list[str]:
    return [fn.name for fn in tree.body if isinstance(fn, ast.FunctionDef) and _module_scoped(fn)
            and _called_names(fn) & COSTLY]


def grouped(tree: ast.Module) -> bool:
    """Whether the module's ``pytestmark`` names ``xdist_group``."""
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "pytestmark" for t in node.targets):
            return "xdist_group" in {n.attr for n in ast.walk(node.value) if isinstance(n, ast.Attribute)}
    return False


def test_pytest_distributes_by_group():
    options = tomllib.loads((TESTS.parent / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]
    words = shlex.split(options["addopts"])
    assert "--dist" in words and words[words.index("--dist") + 1] == "loadgroup", options["addopts"]


def test_every_module_whose_fixture_runs_heli_keeps_its_tests_on_one_worker():
    ungrouped = {}
    for path in sorted(TESTS.rglob("test_*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        costly = costly_module_fixtures(tree)
        if costly and not grouped(tree):
            ungrouped[str(path.relative_to(TESTS))] = costly
    assert not ungrouped, f"module fixtures made once per worker (add pytestmark = pytest.mark.xdist_group(__name__)): {ungrouped}"


def test_the_scan_sees_a_costly_fixture_and_a_group():
    source = '''
import pytest
pytestmark = pytest.mark.xdist_group(__name__)

@pytest.fixture(scope="module")
def made(tmp_path_factory):
    return heli_main("run", "sim.T=0.05")

@pytest.fixture
def cheap():
    return heli_main("run")
'''
    tree = ast.parse(source)
    assert costly_module_fixtures(tree) == ["made"] and grouped(tree)
    assert not grouped(ast.parse(source.replace("pytestmark = pytest.mark.xdist_group(__name__)", "")))
