"""pyproject lists every subpackage (the configs live outside heli_cli/ and need an explicit list)."""

import tomllib

from paths import ROOT


def test_every_subpackage_is_listed():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for top in ("heli_cli", "hydra_plugins")
             for p in (ROOT / top).rglob("__init__.py")}  # hydra_plugins: heli's Hydra plugins (a namespace package)
    assert found | {"heli_cli.conf", "heli_cli.experiments"} == listed


def test_every_folder_of_modules_is_a_package():
    """A folder of modules without __init__.py imports from a checkout, but a wheel built from the list leaves it out."""
    folders = {p.parent for p in (ROOT / "heli_cli").rglob("*.py") if "__pycache__" not in p.parts}
    assert all((folder / "__init__.py").is_file() for folder in folders), sorted(
        str(f.relative_to(ROOT)) for f in folders if not (f / "__init__.py").is_file())


def test_configs_are_package_data():
    import importlib.resources

    root = importlib.resources.files("heli_cli.conf")
    assert root.joinpath("config.yaml").is_file() and root.joinpath("case", "1.yaml").is_file()
