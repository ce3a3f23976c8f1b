"""What a user can choose on the command line: the config groups and their options.

``group_options`` reads the option files of ``conf/`` (no Hydra, fast enough for
``heli run --help``). ``SCHEMA_PREFIX`` names the schema nodes heli registers in
Hydra's ConfigStore (``base_controller``, ...), which are not options.
"""

from __future__ import annotations

from importlib import resources

#: ConfigStore names of heli's schemas start with this; they are no options (``config/schema.py``).
SCHEMA_PREFIX = "base_"


def group_options() -> dict[str, list[str]]:
    """``{"case": ["1", "2", "3"], "controller": [...], "controller/nominal": [...], ...}``, Hydra's own groups left out."""
    root = resources.files("heli_cli.conf")
    groups: dict[str, list[str]] = {}

    def walk(folder, prefix: str) -> None:
        for entry in sorted(folder.iterdir(), key=lambda e: e.name):
            if entry.is_dir() and entry.name not in ("hydra", "__pycache__"):
                name = f"{prefix}{entry.name}"
                options = sorted(e.name[:-5] for e in entry.iterdir() if e.name.endswith(".yaml"))
                if options:
                    groups[name] = options
                walk(entry, f"{name}/")

    walk(root, "")
    return groups

