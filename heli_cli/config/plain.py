"""A job config as plain containers, read the way the builders read the composed ``DictConfig``.

The builders (``config/build.py`` and the per-group modules) read a config by
attribute (``cfg.controller.c1``), item (``cfg[key]``), ``get`` and ``in``.
OmegaConf validates and resolves on every such read (a hundred and
more per plan); a config without interpolations (``ConfigText.plain``) holds the
same values as plain dicts and lists, so ``PlainNode`` over them gives the
builders the same values at the cost of a dict lookup. ``tests/config/test_config_text.py``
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

    @property
    def data(self) -> dict:
        """The plain dict this is a view of (read it, never write)."""
        return self._data


def strings(value):
    """Every string value in these plain containers (dicts' values, lists' items), depth first."""
    if isinstance(value, str):
        yield value
    elif isinstance(value, dict):
        for v in value.values():
            yield from strings(v)
    elif isinstance(value, list):
        for v in value:
            yield from strings(v)


def has_interpolation(value) -> bool:
    """Whether any string in these plain containers holds ``${`` (an OmegaConf interpolation)."""
    return any("${" in text for text in strings(value))


def _view(value):
    if isinstance(value, dict):
        return PlainNode(value)
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        return [_view(v) for v in value]
    return value


class PlainJobs:
    """Sweep jobs' configs as plain containers, from one composition per set of group choices and one
    application per distinct value override.

    Hydra applies a job's value overrides to the composed config of its group
    choices, in order (``config.apply.apply_overrides``). When the
    overrides set distinct keys, none inside another's, none adds or deletes a key
    and nothing interpolates, each changes only the subtree at its key, and what
    it puts there depends on that override alone. So a job here is the base's
    plain containers with, at each override's key, the subtree that override gives
    when Hydra applies it to the base: computed once per distinct override and
    reused by every job that has it (a grid sweep repeats its values). The same
    error as Hydra's is raised for an override it refuses (it is Hydra's). Where
    those conditions do not hold, ``job`` returns None and the caller composes.
    ``tests/launch/test_batched_launcher.py`` checks the result against Hydra's composition.

    ``load_base(choices)`` gives a fresh copy of the job config of a set of choices
    (without ``hydra``). A job shares its unchanged subtrees with the base: read them, never write.
    """

    def __init__(self, load_base):
        self.load_base = load_base
        self.bases: dict = {}  #: choices -> plain base, or None (it interpolates)
        self.subtrees: dict = {}  #: (choices, override line) -> the subtree at its key, or None (interpolates)
        self.scratch: dict = {}  #: choices -> a copy of the base that overrides which assign are applied to

    def job(self, choices: tuple, values: list) -> dict | None:
        """The job config (plain) of these group choices and parsed value overrides, or None (compose instead)."""
        if choices not in self.bases:
            from omegaconf import OmegaConf

            plain = OmegaConf.to_container(self.load_base(choices), resolve=False, enum_to_str=True)
            self.bases[choices] = None if has_interpolation(plain) else plain
        base = self.bases[choices]
        paths = []
        for o in values:
            if base is None or o.is_add() or o.is_force_add() or o.is_delete() or "${" in o.input_line:
                return None
            path = tuple(o.key_or_group.split("."))
            if any(p[:len(path)] == path or path[:len(p)] == p for p in paths) or not _has_path(base, path):
                return None
            paths.append(path)
        job = base
        for o, path in zip(values, paths):
            value = self._subtree(choices, o, path)
            if value is None:
                return None
            job = _replaced(job, path, value[0])
        return job

    def _subtree(self, choices: tuple, override, path: tuple):
        """(the subtree at ``path`` once Hydra applied ``override`` to the base,), or None where it interpolates."""
        key = (choices, override.input_line)
        if key not in self.subtrees:
            from omegaconf import OmegaConf

            from heli_cli.config.apply import apply_overrides

            cfg = self._scratch(choices, override)
            try:
                apply_overrides(cfg, [override])  # raises Hydra's error for a bad one
            except BaseException:
                self.scratch.pop(choices, None)  # whatever the failed override left there goes with it
                raise
            parent = OmegaConf.select(cfg, ".".join(path[:-1])) if len(path) > 1 else cfg
            if not OmegaConf.is_dict(parent):
                self.subtrees[key] = None
            else:
                value = OmegaConf.to_container(parent, resolve=False, enum_to_str=True)[path[-1]]
                self.subtrees[key] = None if has_interpolation(value) else (value,)
        return self.subtrees[key]

    def _scratch(self, choices: tuple, override):
        """The config to apply ``override`` to: one copy of the base per set of choices for an override that assigns
        (a value that is not a mapping: what it leaves at its key does not depend on what was there, so the
        overrides of other jobs applied before change nothing there); a fresh copy for one that merges a mapping.

        A sweep over seeds has as many distinct overrides as jobs: a fresh copy each (an unpickled base)
        would be most of what reading its job configs costs."""
        if isinstance(override.value(), dict):
            return self.load_base(choices)
        if choices not in self.scratch:
            self.scratch[choices] = self.load_base(choices)
        return self.scratch[choices]


def _has_path(node, path: tuple) -> bool:
    for part in path:
        if not isinstance(node, dict) or part not in node:
            return False
        node = node[part]
    return True


def _replaced(node: dict, path: tuple, value) -> dict:
    """A copy of ``node`` with ``value`` at ``path``: the dicts along the path copied, the rest shared."""
    out = dict(node)
    out[path[0]] = value if len(path) == 1 else _replaced(node[path[0]], path[1:], value)
    return out
