"""Test helper: Hydra's own composition, with each packaged config read once per test session, not once per composition.

``ConfigLoaderImpl.load_configuration`` gives every composition a new ``CachingConfigRepository``,
which reads every YAML file of the defaults list again and loads every structured config again
(``ConfigStore.load``: heli's ``SchemaEntry`` converts its dataclass each time, as the repository
deep-copies the store it caches into). That is ~40 % of a composition (~0.2 s) and compositions
were half of the test suite's CPU time. ``loads_once()`` gives each composition a repository of its own over
the loader's (search path as Hydra sets it, ``hydra.searchpath`` applied to a copy as Hydra does) and
changes only where a first load comes from: a pickled copy of the first load of the same path from
the same sources. Every composition still runs Hydra's defaults list,
merge, struct mode and overrides on objects no other composition has seen. Only what cannot change
during a test session is shared: configs of the installed package (``pkg://``) and ConfigStore
entries (keyed by the entry object, or for heli's ``SchemaEntry`` by its dataclass and header, so a
re-stored other entry or a removed one is loaded afresh). Files in a
``file://`` source (a test's ``--config-dir``) are read as Hydra reads them, every time.
``tests/config/test_config_defaults.py::test_loads_once_composes_what_hydra_composes`` checks it against
Hydra key for key, ``hydra`` node included. ``tests/conftest.py`` turns it on for the whole session
(in-process compositions only: a ``heli`` subprocess composes as a user's does).
"""

from __future__ import annotations

import contextlib
import copy
import pickle

_SHARED = ("pkg://", "structured://")


def _hydras_own():
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    return ConfigLoaderImpl.__dict__["_parse_overrides_and_create_caching_repo"]


HYDRAS_OWN = _hydras_own()  #: Hydra's repository maker, as imported (before any ``loads_once``)


@contextlib.contextmanager
def hydras_own():
    """Within this block Hydra makes its repositories as it does unpatched (for the check of ``loads_once``)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl

    patched = ConfigLoaderImpl.__dict__["_parse_overrides_and_create_caching_repo"]
    ConfigLoaderImpl._parse_overrides_and_create_caching_repo = HYDRAS_OWN
    try:
        yield
    finally:
        ConfigLoaderImpl._parse_overrides_and_create_caching_repo = patched


def _store_entry(config_path: str):
    """What a load of ``config_path`` from the ConfigStore depends on: for heli's ``SchemaEntry`` its dataclass and
    header (``register()`` stores new entries of the same classes at every composition), else the entry object."""
    from hydra.core.config_store import ConfigStore

    try:
        entry = ConfigStore.instance()._load(config_path if config_path.endswith(".yaml") else f"{config_path}.yaml")
    except Exception:
        return None
    if type(entry).__name__ == "SchemaEntry":
        return (entry.schema, entry.name, entry.group, entry.package, entry.provider)
    return (entry,)


def _same(a, b) -> bool:
    """The same entry (``is``), or a ``SchemaEntry`` of the same dataclass (``is``) with an equal header."""
    if a is None or b is None or len(a) != len(b):
        return a is b
    return a[0] is b[0] and a[1:] == b[1:]


@contextlib.contextmanager
def loads_once():
    """Within this block Hydra's compositions share their first loads (see the module docstring)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.config_repository import CachingConfigRepository

    real = ConfigLoaderImpl._parse_overrides_and_create_caching_repo
    pickled: dict[tuple, tuple[object, bytes]] = {}  # (sources, path) -> (ConfigStore entry or None, first load)

    class OnceRepo(CachingConfigRepository):
        def load_config(self, config_path: str):
            key = f"config_path={config_path}"  # one object per path within a composition, as Hydra's cache
            if key not in self.cache:
                self.cache[key] = self._first_load(config_path)
            return self.cache[key]

        def _first_load(self, config_path: str):
            shared = (tuple((s.provider, s.path) for s in self.delegate.get_sources()), config_path)
            entry = _store_entry(config_path)
            if shared in pickled and _same(pickled[shared][0], entry):
                return pickle.loads(pickled[shared][1])
            ret = self.delegate.load_config(config_path=config_path)
            if ret is not None and str(ret.path).startswith(_SHARED):
                try:
                    pickled[shared] = (entry, pickle.dumps(ret))
                except Exception:  # a schema of a local class: loaded afresh every time
                    pickled.pop(shared, None)
            return ret

        def initialize_sources(self, config_search_path) -> None:  # a hydra.searchpath: on a copy, as Hydra's
            self.delegate = copy.deepcopy(self.delegate)
            self.delegate.initialize_sources(config_search_path)

    def create(self, config_name, overrides):
        """Hydra's ``_parse_overrides_and_create_caching_repo`` with a ``OnceRepo`` over the loader's repository
        itself: Hydra deep-copies it (and the whole ConfigStore it holds) only to keep ``initialize_sources`` off
        it, which ``OnceRepo`` does on a copy when it is called; its loads read the live store, which Hydra's
        copy snapshots at that moment."""
        from hydra.core.override_parser.overrides_parser import OverridesParser

        parsed = OverridesParser.create().parse_overrides(overrides=overrides)
        repo = OnceRepo.__new__(OnceRepo)
        repo.delegate, repo.cache = self.repository, {}
        self._process_config_searchpath(config_name, parsed, repo)
        return parsed, repo

    ConfigLoaderImpl._parse_overrides_and_create_caching_repo = create
    try:
        yield
    finally:
        ConfigLoaderImpl._parse_overrides_and_create_caching_repo = real
