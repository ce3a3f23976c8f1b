"""``OmegaConf.to_yaml`` with libyaml's emitter: the same text, at a fraction of the cost.

``OmegaConf.to_yaml`` converts the config to plain containers, then dumps them
with PyYAML's pure-Python emitter and OmegaConf's string representer (quotes a
string that would read back as a bool, int or float). This keeps the container
conversion and that representer (``_str_representer``: the same rule) and swaps
only the emitter for libyaml's (``yaml.CDumper``), which writes the same
block-style YAML. A sweep job dumps
three or four configs (its ``.hydra/`` snapshot, the config hash), so this is a
fair share of a batched job's cost. Without libyaml it is ``OmegaConf.to_yaml``.
``tests/launch/test_batched_launcher.py`` checks the two give the same text.
"""

from __future__ import annotations

import yaml
from omegaconf import OmegaConf

from heli_cli.config.plain import PlainNode, has_interpolation

_DUMPER = None

#: The texts YAML 1.1 reads as a bool, which ``OmegaConf.to_yaml`` quotes (omegaconf's ``YAML_BOOL_TYPES``).
_YAML_BOOLS = frozenset(("y", "Y", "yes", "Yes", "YES", "n", "N", "no", "No", "NO", "true", "True", "TRUE",
                         "false", "False", "FALSE", "on", "On", "ON", "off", "Off", "OFF"))


def _reads_as_number(text: str) -> bool:
    for number in (int, float):
        try:
            number(text)
            return True
        except ValueError:
            pass
    return False


def _str_representer(dumper, data: str):
    """A string as ``OmegaConf.to_yaml`` writes it: single-quoted if it would read back as a bool, int or float."""
    quoted = data in _YAML_BOOLS or _reads_as_number(data)
    return dumper.represent_scalar(yaml.resolver.BaseResolver.DEFAULT_SCALAR_TAG, data, style="'" if quoted else None)


def _dumper():
    global _DUMPER
    if _DUMPER is None:
        class OmegaConfCDumper(yaml.CDumper):  # libyaml's emitter, PyYAML's representer and resolver
            pass

        OmegaConfCDumper.add_representer(str, _str_representer)
        _DUMPER = OmegaConfCDumper
    return _DUMPER


def to_yaml(cfg, *, resolve: bool = False, sort_keys: bool = False) -> str:
    """The text of ``OmegaConf.to_yaml(cfg, resolve=resolve, sort_keys=sort_keys)``."""
    if not getattr(yaml, "__with_libyaml__", False):
        return OmegaConf.to_yaml(cfg, resolve=resolve, sort_keys=sort_keys)
    container = OmegaConf.to_container(cfg, resolve=resolve, enum_to_str=True)
    return yaml.dump(container, default_flow_style=False, allow_unicode=True, sort_keys=sort_keys, Dumper=_dumper())


def _dump(container, sort_keys: bool) -> str:
    return yaml.dump(container, default_flow_style=False, allow_unicode=True, sort_keys=sort_keys, Dumper=_dumper())


#: A key that a mapping of the base does not have.
_NOTHING = object()


def _simple(key) -> bool:
    """Whether PyYAML writes ``key`` on one line as a simple key (``key:``): a printable text of at most 100
    characters (another key is written as an explicit one, ``? key`` then ``: value``)."""
    return type(key) is str and len(key) <= 100 and key.isprintable()


def _nested(key, value) -> bool:
    """Whether a changed mapping is written as its ``key:`` line and its entries one by one: a non-empty dict
    under a simple key whose own keys are simple."""
    return type(value) is dict and bool(value) and _simple(key) and all(_simple(k) for k in value)


class Fragments:
    """The YAML text of mappings that share most of their values, at any depth, with one ``base`` mapping.

    Block YAML of a mapping is its entries' texts one after another (no anchors:
    plain containers from OmegaConf share no object), and the text of a nested
    mapping's entry is its ``key:`` line, then its own entries, indented. So the
    text of an entry whose value *is* the base's (the same object: ``PlainJobs``
    and the Hydra node's texts share what a job does not change, down to the leaf
    it changes) is made once and reused, and a changed mapping is written key by
    key: a sweep job dumps only the few values it changes (its seed, a gain, its
    job number), each in its place (``yaml.dump`` of the keys above it, whose lines
    are dropped: the same indentation, so the same line breaks). ``nest``: the
    mappings are the value of this one top-level key (``hydra``). The texts equal
    ``yaml.dump`` of the whole (``tests/config/test_config_text.py``).
    """

    def __init__(self, base: dict, nest: str | None = None):
        self.base = base
        self.nest = nest
        self.texts: dict = {}  #: (path, sort_keys) -> the text of the entry at path whose value is the base's
        self.headers: dict = {}  #: path -> the ``key:`` line of a mapping at path

    def dump(self, mapping: dict, sort_keys: bool = False, without=frozenset()) -> str:
        keys = [k for k in (sorted(mapping) if sort_keys else mapping) if k not in without]
        if not keys:
            return _dump({self.nest: {}} if self.nest else {}, sort_keys)
        parts = [f"{self.nest}:\n"] if self.nest else []
        for key in keys:
            self._entry(parts, (key,), mapping[key], self.base.get(key, _NOTHING), sort_keys)
        return "".join(parts)

    def _entry(self, parts: list, path: tuple, value, base, sort_keys: bool) -> None:
        if value is base:
            if (path, sort_keys) not in self.texts:
                self.texts[path, sort_keys] = self._leaf(path, value, sort_keys)
            parts.append(self.texts[path, sort_keys])
        elif _nested(path[-1], value):
            parts.append(self._header(path))
            below = base if type(base) is dict else {}
            for key in (sorted(value) if sort_keys else value):
                self._entry(parts, path + (key,), value[key], below.get(key, _NOTHING), sort_keys)
        else:
            parts.append(self._leaf(path, value, sort_keys))

    def _chain(self, path: tuple, value) -> dict:
        """``{nest: {path[0]: {... {path[-1]: value}}}}``"""
        for key in reversed(((self.nest,) if self.nest else ()) + path):
            value = {key: value}
        return value

    def _above(self, path: tuple) -> int:
        """How many ``key:`` lines stand above the entry at ``path`` in its chain's dump (``nest`` counts)."""
        return len(path) - (0 if self.nest else 1)

    def _header(self, path: tuple) -> str:
        if path not in self.headers:
            lines = _dump(self._chain(path, {"_": None}), False).split("\n")
            self.headers[path] = lines[self._above(path)] + "\n"
        return self.headers[path]

    def _leaf(self, path: tuple, value, sort_keys: bool) -> str:
        """The text of ``path: value`` at its depth: the dump of its chain without the lines of the keys above."""
        above = self._above(path)
        return _dump(self._chain(path, value), sort_keys).split("\n", above)[above]


class ConfigText:
    """The YAML texts of one job config that a run writes or hashes, from one container conversion.

    A job needs its config as written (``.hydra/config.yaml``), resolved (the
    recording's config panel) and resolved with sorted keys and without its labels
    (the config hash). Each is ``to_yaml`` of the config; converting an OmegaConf
    config to plain containers is the slow part, and a config with no interpolation
    (no ``${`` in any value: heli's own configs) reads the same resolved or not, so
    here all three come from one conversion. A config with interpolations (or no
    libyaml) gets ``to_yaml`` per text. The config must not change meanwhile.
    """

    def __init__(self, cfg, plain: dict | None = None, fragments: Fragments | None = None):
        """``plain``: the config as plain containers already, without interpolation (``config.plain.PlainJobs``);
        ``fragments``: the texts of the values it shares with its base (``PlainJobs``), for the dumps."""
        self.cfg = cfg
        self._texts: dict = {}
        self.fragments = fragments
        if plain is None and isinstance(cfg, PlainNode):
            plain = cfg.data
        container = None
        if getattr(yaml, "__with_libyaml__", False):
            container = plain if plain is not None else OmegaConf.to_container(cfg, resolve=False, enum_to_str=True)
            if plain is None and has_interpolation(container):
                container = None
        #: the config as plain containers when it has no interpolation (then resolved = as written), else None
        self.plain: dict | None = container

    def _text(self, name: str, resolve: bool) -> str:
        name = name if self.plain is None else "plain"
        if name not in self._texts:
            self._texts[name] = (to_yaml(self.cfg, resolve=resolve) if self.plain is None else
                                 _dump(self.plain, False) if self.fragments is None else self.fragments.dump(self.plain))
        return self._texts[name]

    def as_written(self) -> str:
        """``to_yaml(cfg)``: the snapshot's ``config.yaml``."""
        return self._text("written", resolve=False)

    def resolved(self) -> str:
        """``to_yaml(cfg, resolve=True)``."""
        return self._text("resolved", resolve=True)

    def plain_sorted(self, without: frozenset | set = frozenset()) -> str:
        """``to_yaml(cfg without the top-level keys in `without`, resolve=True, sort_keys=True)``; only when
        ``plain`` is not None (a config with interpolations resolves differently without those keys)."""
        assert self.plain is not None
        if self.fragments is not None:
            return self.fragments.dump(self.plain, sort_keys=True, without=without)
        return _dump({k: v for k, v in self.plain.items() if k not in without}, True)
