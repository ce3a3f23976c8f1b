"""The registry of option kinds: which schema class a group's ``kind`` names.

An option class registers itself with ``@kind(group, name)`` and carries its own
``build``; ``build.py`` finds a config's class here and ``schema.py`` stores every
registered class in Hydra's ConfigStore. So a new envelope, reference, disturbance
or controller kind is one class (in ``config/<group>.py``) and one YAML file.
"""

from __future__ import annotations

from heli_cli.config.values import choice

#: group -> kind name -> schema class (a dataclass with a ``build`` staticmethod).
KINDS: dict[str, dict[str, type]] = {}
#: group -> ConfigStore name (``base_<kind>`` unless given) -> schema class.
STORED: dict[str, dict[str, type]] = {}
#: The key that names the kind, where it is not ``kind``.
KIND_KEYS = {"controller": "variant"}


def kind(group: str, *names: str, store: str | None = None):
    """Class decorator: the schema (and builder) of the ``group`` options whose kind is one of ``names``."""

    def register(cls: type) -> type:
        for name in names:
            KINDS.setdefault(group, {})[name] = cls
        STORED.setdefault(group, {})[store or f"base_{names[0]}"] = cls
        return cls

    return register


def kind_of(group: str, cfg) -> type:
    """The schema class of a composed group node; ConfigError naming the key and the allowed kinds."""
    key = KIND_KEYS.get(group, "kind")
    return KINDS[group][choice(cfg[key], f"{group}.{key}", tuple(KINDS[group]))]
