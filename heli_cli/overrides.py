"""The override grammar heli reads: an override's key, Hydra's own keys, a sweep's jobs.

Light on purpose (Hydra's parser is imported only to split a sweep): the
commands that list and tabulate runs import it too.
"""

from __future__ import annotations


def key_of(override: str) -> str:
    """``+hydra.launcher.n_jobs=2`` -> ``hydra.launcher.n_jobs``; ``hydra/launcher=joblib`` -> ``hydra/launcher``."""
    return override.split("=", 1)[0].lstrip("+~")


def is_hydra_key(key: str) -> bool:
    return key == "hydra" or key.startswith(("hydra.", "hydra/"))


def split_jobs(overrides: list[str]) -> list[list[str]]:
    """Each job's overrides, in job order, as Hydra's ``BasicSweeper`` makes them (may raise)."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parsed = OverridesParser.create().parse_overrides(overrides)
    return [job for batch in BasicSweeper.split_arguments(parsed, None) for job in batch]
