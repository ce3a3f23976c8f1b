"""A job config as plain containers, read the way the builders read the composed ``DictConfig``.

The builders (``config/build.py`` and the per-group modules) read a config by
attribute (``cfg.controller.c1``), item (``cfg[key]``), ``get`` and ``in``.
OmegaConf validates and resolves on every such read (~15 us each, a hundred and
more per plan); a config without interpolations (``ConfigText.plain``) holds the
same values as plain dicts and lists, so ``PlainNode`` over them gives the
builders the same values at the cost of a dict lookup. ``tests/test_config_plain.py``
checks that plans built both ways are the same.
"""

from __future__ import annotations

from collections.abc import Mapping


class PlainNode(Mapping):
    """A read-only view of a plain dict with attribute access; nested dicts are views too."""

    __slots__ = ("_data",)

    def __init__(self, data: dict):
        self._data = data

    def __getattr__(self, key: str):
        try:
            return _view(self._data[key])
        except KeyError:
            raise AttributeError(key) from None

    def __getitem__(self, key):
        return _view(self._data[key])

    def __iter__(self):
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __repr__(self) -> str:
        return repr(self._data)


def _view(value):
    if isinstance(value, dict):
        return PlainNode(value)
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        return [_view(v) for v in value]
    return value
