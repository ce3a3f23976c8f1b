"""What a user can choose on the command line: the config groups and their options, and the words typed so far.

``group_options`` reads the option files of ``conf/`` (no Hydra, fast enough for
``heli run --help``); ``_split_words`` undoes the shell's split of an override at
``=`` for ``config.completion``. ``SCHEMA_PREFIX`` names the schema nodes heli
registers in Hydra's ConfigStore (``base_controller``, ...), which are not options.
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


def _split_words(words: list[str], incomplete: str) -> tuple[list[str], str, str]:
    """Undo the shell's split at ``=`` (bash breaks ``case=1`` into ``case``, ``=``, ``1``).

    Returns (the overrides before the word, the word, the part of it the shell already shows).
    """
    words = list(words)
    shown_prefix = ""
    if words and words[-1] == "=":
        words.pop()
        key = words.pop() if words else ""
        shown_prefix = f"{key}="
        incomplete = shown_prefix + incomplete
    elif incomplete == "=" and words:
        shown_prefix = f"{words[-1]}="
        incomplete = words.pop() + "="
    joined: list[str] = []
    for word in words:  # an earlier override split the same way: key = value
        if joined and (word == "=" or joined[-1].endswith("=")):
            joined[-1] += word
        else:
            joined.append(word)
    return joined, incomplete, shown_prefix
