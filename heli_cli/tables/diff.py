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
the sweep, in job order. What a side cannot read is said, not guessed: a ``metrics.json``
that is ``missing`` or ``corrupt`` (its reason), a snapshot that is absent or refused
(``sinks.safe_read``: not a regular file, too large, aliases that expand too far) leaves
the config not compared (``RunDiff.config`` is None), with the reason in ``RunDiff.problems``.
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from heli_cli.errors import KeyedError
from heli_cli.sinks.run_folder import (CONFIG_SNAPSHOT, SNAPSHOT, is_job, is_sweep, load_config_snapshot, read_metrics,
                                       read_yaml, snapshot_choices, usable)
from heli_cli.sinks.safe_read import Unreadable
from heli_cli.tables.collect import config_text
from heli_cli.metrics.labels import is_count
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
    #: ``key``, ``A``, ``B``: the config keys (and group choices) that differ; None if a snapshot cannot be read
    config: pd.DataFrame | None
    metrics: pd.DataFrame  #: ``DIFF_COLUMNS``, one row per metric either run has
    #: What could not be read, one line each (``A: metrics.json: ...``).
    problems: tuple[str, ...] = ()


def flat_config(folder: Path) -> dict[str, str]:
    """The run's resolved config as ``{dotted key: value text}``, group choices under their group's name.

    Raises FileNotFoundError without a ``.hydra/config.yaml``, ``Unreadable`` for a snapshot file refused.
    """
    from omegaconf import OmegaConf

    try:
        snapshot = load_config_snapshot(folder)
    except (FileNotFoundError, Unreadable):
        raise
    except Exception:  # YAML that OmegaConf does not take (a key that is not text): as plain data
        data = read_yaml(Path(folder) / CONFIG_SNAPSHOT)
    else:
        try:
            data = OmegaConf.to_container(snapshot, resolve=True)
        except Exception:  # an interpolation that does not resolve here and now: as written
            data = OmegaConf.to_container(snapshot, resolve=False)
    flat: dict[str, str] = {}
    _flatten(data if isinstance(data, dict) else {}, "", flat)
    for group, choice in snapshot_choices(folder, strict=True).items():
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


def _changes(fa: dict[str, str], fb: dict[str, str]) -> pd.DataFrame:
    """The keys whose value differs (or that one side lacks), sorted by key."""
    rows = [(k, fa.get(k, ABSENT), fb.get(k, ABSENT)) for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]
    return pd.DataFrame(rows, columns=["key", "A", "B"])


def _side_config(folder: Path, side: str, problems: list[str]) -> dict[str, str] | None:
    """``flat_config(folder)``, or None with the reason appended to ``problems``."""
    try:
        return flat_config(folder)
    except FileNotFoundError:
        problems.append(f"{side}: no {folder / CONFIG_SNAPSHOT}")
    except Unreadable as exc:  # its text starts with the file's name, a file of the snapshot folder
        problems.append(f"{side}: {folder / SNAPSHOT}/{exc}")
    return None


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


#: The columns of ``metric_deltas`` that hold numbers.
NUMBER_COLUMNS = ("A", "B", "B-A", "relative")


def shown_deltas(deltas: pd.DataFrame, precision: int) -> pd.DataFrame:
    """``metric_deltas`` as text for people: a count (``violations_1``) as a whole number (its relative change with
    ``precision`` decimals), every other number as ``export.float_text``, missing ``--``."""
    from heli_cli.tables.export import MISSING, float_text

    def text(value: float, whole: bool) -> str:
        if not math.isfinite(value):
            return MISSING if math.isnan(value) else float_text(value, precision)
        return f"{value:.0f}" if whole else float_text(value, precision)

    out = deltas.astype({c: object for c in NUMBER_COLUMNS})
    for i, name in enumerate(deltas["metric"]):
        for column in NUMBER_COLUMNS:
            out.iat[i, out.columns.get_loc(column)] = text(deltas[column].iat[i], is_count(name) and column != "relative")
    return out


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
    problems = [f"{side}: {payload['error']}" for side, payload in (("A", pa), ("B", pb)) if not usable(payload)]
    fa, fb = _side_config(a, "A", problems), _side_config(b, "B", problems)
    config = _changes(fa, fb) if fa is not None and fb is not None else None
    return RunDiff(a, b, (pa["status"], pb["status"]), config, metric_deltas(pa, pb, patterns), tuple(problems))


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
