"""Two runs side by side (``heli diff A B``): the config keys that differ, then the metric deltas.

The configs are the runs' ``.hydra/config.yaml`` snapshots, loaded with OmegaConf
and resolved (an interpolation that no longer resolves, e.g. a missing
environment variable, is compared as written), flattened to dotted keys
(``controller.c1``; a list is one value), plus the config-group choices of
``.hydra/hydra.yaml`` (``controller``: ``full`` / ``no_blf``; Hydra's own groups
left out). The metrics are every number of the runs' ``metrics.json``: A, B,
``B - A`` and ``(B - A) / |A|`` (none where A is 0), with the metric's unit
(``metrics.labels``).

A sweep folder on one side compares the run on the other side with each job of
the sweep, in job order.
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from heli_cli.errors import KeyedError
from heli_cli.sinks.run_folder import (is_job, is_sweep, load_config_snapshot, read_metrics, snapshot_choices,
                                       snapshot_config)
from heli_cli.tables.collect import config_text
from heli_cli.tables.columns import unit_of

#: Shown for a key one side does not have.
ABSENT = "(absent)"
DIFF_COLUMNS = ("metric", "unit", "A", "B", "B-A", "relative")


class DiffError(KeyedError):
    """A path that is no run or sweep folder; ``key`` is ``A`` or ``B``."""


@dataclass(frozen=True)
class RunDiff:
    a: Path
    b: Path
    status: tuple[str, str]  #: metrics.json's status of A and B
    config: pd.DataFrame  #: ``key``, ``A``, ``B``: the config keys (and group choices) that differ
    metrics: pd.DataFrame  #: ``DIFF_COLUMNS``, one row per metric either run has


def flat_config(folder: Path) -> dict[str, str]:
    """The run's resolved config as ``{dotted key: value text}``, group choices under their group's name."""
    try:
        from omegaconf import OmegaConf

        data = OmegaConf.to_container(load_config_snapshot(folder), resolve=True)
    except Exception:  # an interpolation that does not resolve here and now, or a damaged snapshot: as written
        data = snapshot_config(folder)
    flat: dict[str, str] = {}
    _flatten(data if isinstance(data, dict) else {}, "", flat)
    for group, choice in snapshot_choices(folder).items():
        if not str(group).startswith("hydra"):
            flat[str(group)] = config_text(choice)
    return flat


def _flatten(node: dict, prefix: str, out: dict) -> None:
    for key, value in node.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            _flatten(value, f"{name}.", out)
        else:
            out[name] = "null" if value is None else '""' if value == "" else config_text(value)


def config_changes(a: Path, b: Path) -> pd.DataFrame:
    """The keys whose value differs (or that one side lacks), sorted by key."""
    fa, fb = flat_config(a), flat_config(b)
    rows = [(k, fa.get(k, ABSENT), fb.get(k, ABSENT)) for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]
    return pd.DataFrame(rows, columns=["key", "A", "B"])


def _numbers(payload: dict) -> dict[str, float]:
    metrics = payload.get("metrics") if isinstance(payload.get("metrics"), dict) else {}
    return {k: float(v) for k, v in metrics.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}


def metric_deltas(a: dict, b: dict, patterns=()) -> pd.DataFrame:
    """A, B, B - A and (B - A) / |A| of every metric either payload has (``patterns``: names or globs to keep)."""
    na, nb = _numbers(a), _numbers(b)
    names = list(dict.fromkeys([*na, *nb]))
    if patterns:
        names = [n for n in names if any(fnmatch.fnmatchcase(n, p) for p in patterns)]
    rows = []
    for name in names:
        va, vb = na.get(name, math.nan), nb.get(name, math.nan)
        delta = vb - va
        relative = delta / abs(va) if va and math.isfinite(va) else math.nan
        unit = unit_of(name)
        rows.append((name, unit if unit and unit != "-" else "", va, vb, delta, relative))
    return pd.DataFrame(rows, columns=list(DIFF_COLUMNS)).astype(
        {"A": "float64", "B": "float64", "B-A": "float64", "relative": "float64"})


def _kind(path: Path, key: str) -> str:
    if not path.exists():
        raise DiffError(key, f"no such folder: {path}")
    if is_sweep(path):
        return "sweep"
    if is_job(path):
        return "run"
    raise DiffError(key, f"not a run or sweep folder (no metrics.json, .hydra/ or multirun.yaml): {path}")


def compare(a: Path, b: Path, patterns=()) -> RunDiff:
    """One run against another."""
    pa, pb = read_metrics(a), read_metrics(b)
    return RunDiff(a, b, (pa["status"], pb["status"]), config_changes(a, b), metric_deltas(pa, pb, patterns))


def diff(a: str | Path, b: str | Path, patterns=()) -> list[RunDiff]:
    """``A`` against ``B``: one RunDiff, or one per job when one side is a sweep folder; raises DiffError."""
    from heli_cli.tables.collect import find_jobs

    a, b = Path(a), Path(b)
    kinds = _kind(a, "A"), _kind(b, "B")
    if kinds == ("sweep", "sweep"):
        raise DiffError("B", "compare a run with a sweep, or two runs: both are sweep folders")
    if kinds == ("run", "run"):
        return [compare(a, b, patterns)]
    sweep, key = (b, "B") if kinds[1] == "sweep" else (a, "A")
    jobs = [j.path for j in find_jobs([sweep], expected=False)]
    if not jobs:
        raise DiffError(key, f"the sweep has no job folders yet: {sweep}")
    return [compare(a, job, patterns) if key == "B" else compare(job, b, patterns) for job in jobs]
