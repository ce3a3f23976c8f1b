"""``OmegaConf.to_yaml`` with libyaml's emitter: the same text, about three times faster.

``OmegaConf.to_yaml`` converts the config to plain containers, then dumps them
with PyYAML's pure-Python emitter and OmegaConf's string representer (quotes a
string that would read back as a bool, int or float). This keeps the container
conversion and the representer and swaps only the emitter for libyaml's
(``yaml.CDumper``), which writes the same block-style YAML. A sweep job dumps
three or four configs (its ``.hydra/`` snapshot, the config hash), so this is a
fair share of a batched job's cost. Without libyaml it is ``OmegaConf.to_yaml``.
``tests/test_batched_launcher.py`` checks the two give the same text.
"""

from __future__ import annotations

import yaml
from omegaconf import OmegaConf
from omegaconf._utils import get_omega_conf_dumper

from heli_cli.config.plain import PlainNode, has_interpolation

_DUMPER = None


def _dumper():
    global _DUMPER
    if _DUMPER is None:
        class OmegaConfCDumper(yaml.CDumper):  # libyaml's emitter, PyYAML's representer and resolver
            pass

        OmegaConfCDumper.add_representer(str, get_omega_conf_dumper().str_representer)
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


class Fragments:
    """The YAML text of mappings that share most of their top-level values with one ``base`` mapping.

    Block YAML of a mapping is its entries' texts one after another (no anchors:
    plain containers from OmegaConf share no object), so the text of an entry whose
    value *is* the base's (the same object: ``PlainJobs`` shares what a job does not
    change) is made once and reused. ``nest``: the mappings are the value of this one
    top-level key (``hydra``), and their entries are dumped under it (the same
    indentation, so the same line breaks). The texts equal ``yaml.dump`` of the
    whole (``tests/test_config_text.py``).
    """

    def __init__(self, base: dict, nest: str | None = None):
        self.base = base
        self.nest = nest
        self.texts: dict = {}

    def dump(self, mapping: dict, sort_keys: bool = False, without=frozenset()) -> str:
        keys = [k for k in (sorted(mapping) if sort_keys else mapping) if k not in without]
        if not keys:
            return _dump({self.nest: {}} if self.nest else {}, sort_keys)
        parts = [f"{self.nest}:\n"] if self.nest else []
        for key in keys:
            value = mapping[key]
            if key in self.base and self.base[key] is value:
                if (key, sort_keys) not in self.texts:
                    self.texts[key, sort_keys] = self._entry(key, value, sort_keys)
                parts.append(self.texts[key, sort_keys])
            else:
                parts.append(self._entry(key, value, sort_keys))
        return "".join(parts)

    def _entry(self, key, value, sort_keys: bool) -> str:
        if self.nest is None:
            return _dump({key: value}, sort_keys)
        return _dump({self.nest: {key: value}}, sort_keys)[len(self.nest) + 2:]  # without the "nest:\n" line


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
