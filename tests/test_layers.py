"""The dependency rule of docs/architecture.md: every import of the package points down (or stays on its floor)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "heli_cli"

#: Floors from the top; a module may import from its own floor or a lower one.
FLOORS = {
    "__main__": 10, "api": 10, "cli": 10,
    "launch": 9,
    "studies": 8, "tables": 8,
    "config": 7,
    "montecarlo": 6, "sinks": 6,
    "metrics": 5,
    "sim": 4,
    "control": 3,
    "model": 2, "scenario": 2, "plots": 2,
    "errors": 1, "overrides": 1, "environment": 1, "conf": 1, "__init__": 1,
}


def floor_of(module: str) -> int:
    """``heli_cli.sim.compiled`` -> the floor of ``sim``."""
    parts = module.split(".")
    return FLOORS[parts[1] if len(parts) > 1 else "__init__"]


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every heli_cli import in the file, lazy imports inside functions included."""
    module = "heli_cli." + ".".join(path.relative_to(PACKAGE).with_suffix("").parts)
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("heli_cli")]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: resolve against the importing module
                base = ".".join(module.split(".")[:-node.level] + ([base] if base else []))
            if base == "heli_cli":  # from heli_cli import api: the submodule is the target
                found += [(node.lineno, f"heli_cli.{a.name}") for a in node.names]
            elif base.startswith("heli_cli"):
                found.append((node.lineno, base))
    return found


def test_every_import_points_down():
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        module = "heli_cli." + ".".join(path.relative_to(PACKAGE).with_suffix("").parts)
        here = floor_of(module) if module != "heli_cli.__init__" else FLOORS["__init__"]
        for line, target in imports(path):
            if target in ("heli_cli", "heli_cli.__version__"):  # the version: the package's face, floor 1
                continue
            if module == "heli_cli.__init__" and target == "heli_cli.api":
                continue  # the package's face hands the API on, lazily
            if floor_of(target) > here:
                upward.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {target}")
    assert not upward, "imports that run back up:\n" + "\n".join(upward)


def test_every_folder_has_a_floor():
    folders = {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"}
    files = {p.stem for p in PACKAGE.glob("*.py")}
    assert folders | files <= set(FLOORS), (folders | files) - set(FLOORS)
