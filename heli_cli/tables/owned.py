"""Which job and sweep folders heli made: what ``heli clean`` and ``heli table --save`` may change.

heli's mark on a job folder is the ``provenance`` of its ``metrics.json``
(``launch/job.py``): ``heli_version`` and ``config_hash``, the hash of the job's
config as ``config.plan.config_hash`` computes it. A job folder is heli's when
that hash is the hash of its ``.hydra/config.yaml`` read back: a hand-written
``metrics.json``, or one from another Hydra application, carries no such pair
(and one copied beside another job's snapshot carries the wrong hash). Every
job folder heli writes carries the mark, and so do those of earlier versions,
except a job stopped before it began or whose plan was refused: those had no
provenance, and are left alone like any other folder.

A sweep folder is heli's when at least one of its jobs is and no job with a
readable ``metrics.json`` is foreign; jobs that are unfinished or damaged
count neither way.
"""

from __future__ import annotations

import re
from pathlib import Path

from heli_cli.sinks import run_folder, safe_read
from heli_cli.sinks.run_folder import usable

#: The largest ``.hydra/config.yaml`` read back (heli's are a few kB).
MAX_SNAPSHOT_BYTES = 1 << 20
_HASH = re.compile(r"^[0-9a-f]{16}$")
#: An interpolation that calls a resolver (``${oc.env:X}``, ``${now:...}``): never resolved from a folder's file.
_RESOLVER = re.compile(r"\$\{[^}]*:")

_LOADER = None


def _loader():
    """libyaml's safe loader reading what OmegaConf's dumper writes as OmegaConf reads it: no dates."""
    global _LOADER
    if _LOADER is None:
        import yaml

        base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

        class SnapshotLoader(base):
            pass

        SnapshotLoader.yaml_implicit_resolvers = {
            first: [(tag, regexp) for tag, regexp in resolvers if tag != "tag:yaml.org,2002:timestamp"]
            for first, resolvers in base.yaml_implicit_resolvers.items()}
        _LOADER = SnapshotLoader
    return _LOADER


def _small_regular_text(path: Path) -> str | None:
    """The text of ``path`` if it is a regular file, not a symlink, that ``safe_read`` accepts; None otherwise."""
    if path.is_symlink():
        return None
    try:
        return safe_read.read_yaml_text(path, limit=MAX_SNAPSHOT_BYTES)
    except (OSError, safe_read.Unreadable):
        return None


def _shares_nodes(value, seen: set) -> bool:
    """Whether a mapping or list occurs twice (a YAML alias, which heli's dumper never writes)."""
    if isinstance(value, (dict, list)):
        if id(value) in seen:
            return True
        seen.add(id(value))
        return any(_shares_nodes(v, seen) for v in (value.values() if isinstance(value, dict) else value))
    return False


def snapshot_hash(folder: Path) -> str | None:
    """``config_hash`` of the job config in ``folder/.hydra/config.yaml``; None if there is none heli could hash.

    A config whose values interpolate other values is resolved as the run did; one that calls a
    resolver, uses YAML aliases or is not a mapping is not hashed (heli writes none of them).
    """
    import yaml

    from heli_cli.config.plain import has_interpolation, strings
    from heli_cli.config.plan import config_hash
    from heli_cli.config.yaml_text import ConfigText

    text = _small_regular_text(Path(folder) / run_folder.CONFIG_SNAPSHOT)
    if text is None:
        return None
    try:
        plain = yaml.load(text, Loader=_loader())
    except (yaml.YAMLError, ValueError, RecursionError):
        return None
    if not isinstance(plain, dict) or _shares_nodes(plain, set()):
        return None
    try:
        if not has_interpolation(plain):
            return config_hash(None, ConfigText(None, plain=plain)) if getattr(yaml, "__with_libyaml__", False) \
                else config_hash(_omegaconf(plain))
        if any(_RESOLVER.search(s) for s in strings(plain)):
            return None
        return config_hash(_omegaconf(plain))
    except Exception:  # an interpolation to a missing key, a value OmegaConf refuses: not a config heli wrote
        return None


def _omegaconf(plain: dict):
    from omegaconf import OmegaConf

    return OmegaConf.create(plain)


def job_problem(folder: Path, payload: dict) -> str | None:
    """Why the job folder with this (usable) ``metrics.json`` payload is not one heli wrote, or None if it is."""
    provenance = payload.get("provenance")
    mark = provenance if isinstance(provenance, dict) else {}
    recorded = mark.get("config_hash")
    if not isinstance(mark.get("heli_version"), str) or not isinstance(recorded, str) or not _HASH.match(recorded):
        return f"its {run_folder.METRICS} carries no heli mark (provenance.heli_version and config_hash)"
    found = snapshot_hash(folder)
    if found is None:
        return f"it has no {run_folder.CONFIG_SNAPSHOT} that heli wrote"
    if found != recorded:
        return f"the config hash in its {run_folder.METRICS} ({recorded}) is not that of its {run_folder.CONFIG_SNAPSHOT} ({found})"
    return None


def sweep_problem(sweep: Path, jobs, known: dict[Path, str | None] | None = None) -> str | None:
    """Why ``sweep`` is not a sweep folder heli made, or None; ``jobs``: its JobFolders (``tables.collect.find_jobs``).

    ``known``: ``job_problem`` of the job folders with a usable ``metrics.json`` that the caller checked already
    (by folder); the ones checked here are added to it.
    """
    known = {} if known is None else known
    sweep = Path(sweep).resolve()
    helis = 0
    for job in jobs:
        if job.sweep is None or Path(job.sweep).resolve() != sweep or not job.path.is_dir():
            continue
        if job.path not in known:
            payload = run_folder.read_metrics(job.path)
            if not usable(payload):
                continue
            known[job.path] = job_problem(job.path, payload)
        problem = known[job.path]
        if problem is not None:
            return f"its job {job.path.name} is not heli's: {problem}"
        helis += 1
    if not helis:
        return "none of its jobs is a finished heli run"
    return None
