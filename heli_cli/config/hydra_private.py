"""Hydra's app object, the one thing heli needs from Hydra beyond its public API.

``hydra.main`` and ``hydra.compose`` are Hydra's public entry points: the first
runs a task from ``sys.argv`` and returns nothing, the second composes one config
(no multirun, no launcher, no ``.hydra/`` snapshot). ``heli run`` needs Hydra's
app object itself, on the argument list it is given: ``app.run`` and
``app.multirun`` (any sweeper and launcher plugin, the job's return value),
``app.compose_config`` (a single run composed once, with its ``hydra`` node),
``app.config_loader`` (the sweep's launcher context). The app is made through
public API (``hydra.initialize_config_module``, ``GlobalHydra``, a search-path
plugin); its methods are those of ``hydra._internal.hydra.Hydra``, a private
class: ``tests/config/test_hydra_private.py`` pins their signatures and the
search path, and fails when an upgrade changes one of them.
"""

from __future__ import annotations

import os

from hydra.plugins.search_path_plugin import SearchPathPlugin

#: The Hydra release these uses were checked against (``tests/config/test_hydra_private.py``).
PINNED_HYDRA = "1.3.8"
#: The version base heli's configs are written for (``hydra.main(version_base=...)`` in ``launch.task``).
VERSION_BASE = "1.3"

_CONFIG_DIRS: list[str] = []  #: the ``--config-dir`` of the app ``hydra_app`` is making (none outside it)


class CommandLineConfigDir(SearchPathPlugin):
    """A ``--config-dir`` on the search path of the app ``hydra_app`` makes, where ``hydra.main`` puts it: after the
    primary config and the other search-path plugins' entries, just before the ConfigStore (which Hydra appends
    after every plugin), provider ``command-line``. Registered after Hydra's plugin scan, so it runs last."""

    def manipulate_search_path(self, search_path) -> None:
        for path in _CONFIG_DIRS:
            search_path.append(provider="command-line", path=f"file://{path}")


def hydra_app(config_path: str, config_dir: str | None = None, task_name: str = "heli"):
    """Hydra's app object for the primary config at ``config_path`` (``pkg://heli_cli.conf``) and a
    ``--config-dir``, registered as the global Hydra (``GlobalHydra``).

    Its search path is the one ``hydra.main`` builds (Hydra's own configs, the primary config,
    search-path plugins, the ConfigStore), with ``config_dir`` before the ConfigStore as
    ``--config-dir`` puts it (provider ``command-line``): the same ``hydra.runtime.config_sources``.
    Raises ValueError naming ``--config-dir`` for a path that is not a folder.
    """
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.plugins import Plugins

    if not config_path.startswith("pkg://"):
        raise ValueError(f"{config_path}: the primary config is a package (pkg://MODULE)")
    if config_dir is not None:
        config_dir = os.path.abspath(config_dir)
        if not os.path.isdir(config_dir):
            raise ValueError(f"--config-dir: {config_dir} is not a folder")
    Plugins.instance().register(CommandLineConfigDir)
    _CONFIG_DIRS[:] = [] if config_dir is None else [config_dir]
    try:
        # calling_module MODULE.TASK: the primary config pkg://MODULE, hydra.job.name TASK
        initialize_config_module(config_module=config_path.removeprefix("pkg://"), job_name=task_name,
                                 version_base=VERSION_BASE)
    finally:
        _CONFIG_DIRS.clear()
    return GlobalHydra.instance().hydra
