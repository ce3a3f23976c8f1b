"""What a user can choose on the command line: the config groups and their options, and completion.

``group_options`` reads the option files of ``conf/`` (no Hydra, fast enough for
``heli run --help``); ``complete`` asks Hydra's own completion
(``hydra.plugins.completion_plugin``) for the words that can follow, without the
schema nodes heli registers in Hydra's ConfigStore (``base_controller``, ...),
which are not options.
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


def complete(words: list[str], incomplete: str) -> list[str]:
    """Completions of ``incomplete`` after the arguments ``words`` of ``heli run``, by Hydra's completion.

    Groups (``controller=``), options (``controller=no_blf``), keys and their values
    (``controller.c1=``); a Hydra key only when the word starts with ``hydra``.
    """
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.plugins.completion_plugin import DefaultCompletionPlugin

    from heli_cli.overrides import quote_case
    from heli_cli.config.schema import register

    register()
    overrides, word, shown = _split_words([w for w in words if w not in ("-m", "--multirun")], incomplete)
    overrides = quote_case(overrides)
    line = " ".join([*overrides, word]) if word else " ".join(overrides) + " "
    GlobalHydra.instance().clear()
    try:
        with initialize_config_module(config_module="heli_cli.conf", version_base="1.3"):
            found = DefaultCompletionPlugin(GlobalHydra.instance().config_loader())._query(config_name="config", line=line)
    except Exception:  # a half-typed override Hydra cannot parse: nothing to offer
        return []
    finally:
        GlobalHydra.instance().clear()
    keep = []
    for item in found:
        option = item.rpartition("=")[2]
        if option.startswith(SCHEMA_PREFIX) or (item.lstrip("+~").startswith("hydra") and not word.lstrip("+~").startswith("hydra")):
            continue
        keep.append(item[len(shown):] if shown and item.startswith(shown) else item)
    return keep
