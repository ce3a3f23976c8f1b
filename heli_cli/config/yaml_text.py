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


def _has_interpolation(value) -> bool:
    if isinstance(value, str):
        return "${" in value
    if isinstance(value, dict):
        return any(_has_interpolation(v) for v in value.values())
    if isinstance(value, list):
        return any(_has_interpolation(v) for v in value)
    return False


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

    def __init__(self, cfg):
        self.cfg = cfg
        self._texts: dict = {}
        container = None
        if getattr(yaml, "__with_libyaml__", False):
            container = OmegaConf.to_container(cfg, resolve=False, enum_to_str=True)
            if _has_interpolation(container):
                container = None
        #: the config as plain containers when it has no interpolation (then resolved = as written), else None
        self.plain: dict | None = container

    def _text(self, name: str, resolve: bool) -> str:
        name = name if self.plain is None else "plain"
        if name not in self._texts:
            self._texts[name] = (to_yaml(self.cfg, resolve=resolve) if self.plain is None else
                                 yaml.dump(self.plain, default_flow_style=False, allow_unicode=True, sort_keys=False,
                                           Dumper=_dumper()))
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
        kept = {k: v for k, v in self.plain.items() if k not in without}
        return yaml.dump(kept, default_flow_style=False, allow_unicode=True, sort_keys=True, Dumper=_dumper())
