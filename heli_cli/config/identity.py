"""A run's name, tags and notes: labels for the people reading the results, not part of the experiment.

``heli run case=2 name=baseline tags=[paper,case2] notes="first try"`` sets the
three top-level keys of the config (``HeliConfig``). They go into
``metrics.json`` (``name``, ``tags``, ``notes``), the tables and ``heli runs``,
and a name into the run folder's name (``outputs/runs/<date>/<time>-<name>``).

They are left out of the config hash (``config.plan.config_hash``): the hash
says which experiment ran, so renaming or re-tagging a run never makes a
finished job of a resumed sweep "changed", and two runs of the same experiment
under two names share one hash.

A name and every tag must match ``SAFE`` (letters, digits, ``_ . + -``, at most 64
characters, not starting with ``.`` or ``-``): a name becomes part of a folder
name and a tag a cell of a comma-separated list. Notes are any one-line text.

No imports beyond the ground floor: the listing commands read it without Hydra.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from heli_cli.errors import ConfigError

#: The config keys of a run's labels, top-level in the config, in metrics.json and in the tables.
KEYS = ("name", "tags", "notes")
SAFE = re.compile(r"^[A-Za-z0-9_+][A-Za-z0-9_.+-]{0,63}$")
_RULE = "letters, digits, _ . + - (at most 64, not starting with . or -)"


@dataclass(frozen=True)
class RunLabels:
    name: str | None = None  #: a short handle for the run; part of its folder name
    tags: tuple[str, ...] = ()  #: free labels to filter and group by (``heli table --where tags=paper``)
    notes: str = ""  #: a line of free text

    def payload(self) -> dict:
        """The three keys as metrics.json holds them."""
        return {"name": self.name, "tags": list(self.tags), "notes": self.notes}


def check_name(name, key: str = "name") -> str:
    """``name`` if it is a safe folder-name piece; else ConfigError naming ``key``."""
    if not isinstance(name, str) or not SAFE.match(name):
        raise ConfigError(key, f"must be {_RULE}, got {name!r}")
    return name


def build_labels(name, tags, notes) -> RunLabels:
    """The checked labels of a run from the config's ``name``, ``tags``, ``notes``; raises ConfigError."""
    if name is not None:
        check_name(str(name) if isinstance(name, (int, float)) and not isinstance(name, bool) else name)
        name = str(name)
    tags = tuple(str(t) for t in (tags or ()))
    for i, tag in enumerate(tags):
        check_name(tag, f"tags[{i}]")
    if len(set(tags)) != len(tags):
        raise ConfigError("tags", f"must not repeat a tag, got {list(tags)}")
    notes = "" if notes is None else str(notes)
    if "\n" in notes or "\r" in notes:
        raise ConfigError("notes", "must be one line")
    return RunLabels(name, tags, notes)


def labels_of(cfg) -> RunLabels:
    """``build_labels`` of a composed config (an OmegaConf DictConfig or a dict)."""
    return build_labels(cfg.get("name"), cfg.get("tags"), cfg.get("notes"))


def _text(value) -> str | None:
    return value if isinstance(value, str) and value else None


def payload_labels(payload: dict) -> dict:
    """name, tags (one table cell: ``paper,case2``), notes as a job's metrics.json records them (None: none)."""
    tags = payload.get("tags")
    return {"name": _text(payload.get("name")), "notes": _text(payload.get("notes")),
            "tags": _text(",".join(str(t) for t in tags)) if isinstance(tags, list) else None}


def override_labels(overrides: dict) -> dict:
    """The same from a job's overrides (``tags=[a,b]`` as written), for a job that never finished."""
    tags = (overrides.get("tags") or "").strip("[]")
    return {"name": _text(overrides.get("name")) if overrides.get("name") != "null" else None,
            "tags": _text(",".join(t.strip() for t in tags.split(",") if t.strip())), "notes": _text(overrides.get("notes"))}
