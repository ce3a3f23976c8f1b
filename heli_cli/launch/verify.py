"""Rerun a recorded run from its ``.hydra/config.yaml`` snapshot and compare every artefact bit for bit.

The run is executed again, by the same job code (``job.execute``), into a
temporary folder; then the two folders are compared:

- ``metrics.json``: ``status``, ``message``, ``error``, every metric and, for a
  Monte Carlo run, the nested summary ``mc`` (values and their JSON types);
- every column of ``timeseries.parquet``, ``mc_metrics.parquet`` and
  ``mc_worst_timeseries.parquet`` (its type, its nulls and every value's bits),
  and ``mc_summary.json`` exactly;
- the config hash recorded in metrics.json against the hash of the snapshot,
  resolved and typed as the run resolved it (an interpolation such as
  ``${oc.env:SEED}`` in an int field counts as the int).

An artefact the rerun writes that the folder lacks is ``missing``; one the folder
holds that the rerun does not write is reported too. Not compared: wall time,
versions and git state (provenance), warnings, the traceback text and
``recording.rrd`` (a view of the run; its bytes depend on the Rerun version).
The simulation is deterministic (same config, same bits; tests/launch/test_reproducibility.py).

The recorded files are read as every reader of a folder reads them
(``heli_cli.sinks.safe_read``: a regular file only, of bounded size): a recorded
artefact that is a FIFO or too large is a difference; a ``metrics.json`` or a
``.hydra/`` snapshot that cannot be read is ``Unverifiable``, before anything runs.
"""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from heli_cli.sinks.run_folder import (ARTEFACTS, CONFIG_SNAPSHOT, METRICS, SNAPSHOT, load_config_snapshot,
                                       read_payload, snapshot_choices, usable)
from heli_cli.sinks.safe_read import JSON_BYTES, Unreadable, open_binary, read_text

#: Fields of metrics.json compared (the rest is provenance and diagnostics).
RECORD_FIELDS = ("status", "message", "error", "metrics", "mc")


class Unverifiable(Exception):
    """The run folder cannot be read or its config cannot be rebuilt now; the message is one line."""


@dataclass
class Comparison:
    """Outcome of ``compare``: ``differences`` is empty when everything matched exactly."""

    run_dir: Path
    config_hash_matches: bool
    differences: list[str]
    compared: list[str] = field(default_factory=list)  #: what was compared, for the report

    @property
    def matches(self) -> bool:
        return self.config_hash_matches and not self.differences


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def load_record(run_dir: Path) -> dict:
    """metrics.json as written (nulls stay None); Unverifiable unless it has the shape heli writes
    (``sinks.run_folder.read_payload``, the check every reader makes)."""
    path = Path(run_dir) / METRICS
    checked = read_payload(path, nan_nulls=False)
    if not usable(checked):
        reason = str(checked.get("error", "")).removeprefix(f"{METRICS}: ")
        raise Unverifiable(f"{path}: not a readable run record ({reason})")
    return checked


def _typed(choices: dict, snapshot):
    """The snapshot merged into heli's schema for the run's group choices (.hydra/hydra.yaml), so it
    resolves to the types the run had; the plain snapshot when that cannot be rebuilt."""
    from omegaconf import OmegaConf

    from heli_cli.config.compose import compose_config

    try:
        if not choices:  # no hydra.yaml, or one without choices
            return snapshot
        overrides = [f'{group}="{option}"' for group, option in choices.items()
                     if option is not None and not str(group).startswith("hydra/")]
        return OmegaConf.merge(compose_config(*overrides), snapshot)
    except Exception:  # a config folder of its own, or a schema that changed since the run
        return snapshot


def load_snapshot(run_dir: Path):
    """The run's config from ``.hydra/config.yaml``, typed and checked to resolve now."""
    from omegaconf import DictConfig, OmegaConf

    path = Path(run_dir) / CONFIG_SNAPSHOT
    try:
        snapshot = load_config_snapshot(run_dir)
        choices = snapshot_choices(run_dir, strict=True)
    except Unreadable as exc:  # its text starts with the file's name, a file of the snapshot folder
        raise Unverifiable(f"{Path(run_dir) / SNAPSHOT}/{exc}") from None
    except Exception as exc:
        raise Unverifiable(f"{path}: not a readable config snapshot ({_first_line(exc)})") from None
    if not isinstance(snapshot, DictConfig):
        raise Unverifiable(f"{path}: not a readable config snapshot (not a mapping)")
    cfg = _typed(choices, snapshot)
    try:
        OmegaConf.to_container(cfg, resolve=True)
    except Exception as exc:
        key = getattr(exc, "full_key", None)
        raise Unverifiable(f"{path}: {key + ': ' if key else ''}does not resolve now ({_first_line(exc)})") from None
    return cfg


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _diff(label: str, old, new, out: list[str]) -> None:
    """Append a line per difference between two JSON values (types count: 1 is not 1.0)."""
    if isinstance(old, dict) and isinstance(new, dict):
        for key in list(new) + [k for k in old if k not in new]:
            if key not in old:
                out.append(f"{label}.{key}: missing (now {_short(new[key])})")
            elif key not in new:
                out.append(f"{label}.{key}: recorded {_short(old[key])}, not written now")
            else:
                _diff(f"{label}.{key}", old[key], new[key], out)
    elif isinstance(old, list) and isinstance(new, list) and len(old) == len(new):
        for i, (a, b) in enumerate(zip(old, new)):
            _diff(f"{label}[{i}]", a, b, out)
    elif type(old) is not type(new) or old != new:
        out.append(f"{label}: recorded {_short(old)}, now {_short(new)}")


def _same_bits(a, b) -> bool:
    """Two pyarrow columns of one type hold the same nulls and the same bits."""
    import pyarrow as pa

    if a.null_count != b.null_count or (a.null_count and not a.is_null().equals(b.is_null())):
        return False
    if pa.types.is_floating(a.type):
        x, y = a.to_numpy(), b.to_numpy()
        return np.array_equal(x.view(f"u{x.itemsize}"), y.view(f"u{y.itemsize}"))
    return a.equals(b)


def _compare_parquet(name: str, old: Path, new: Path, out: list[str]) -> None:
    """Column by column (one column of each file in memory at a time)."""
    import pyarrow.parquet as pq

    fresh = pq.ParquetFile(new)
    try:
        with open_binary(old) as file:  # a regular file only: a FIFO would block the reader
            try:
                recorded = pq.ParquetFile(file)
                rows, columns = recorded.metadata.num_rows, recorded.schema_arrow.names
            except Exception as exc:
                out.append(f"{name}: unreadable ({_first_line(exc)})")
                return
            _compare_columns(name, recorded, fresh, rows, columns, out)
    except FileNotFoundError:
        out.append(f"{name}: gone while compared")
    except Unreadable as exc:
        out.append(str(exc))


def _compare_columns(name: str, recorded, fresh, rows: int, columns: list[str], out: list[str]) -> None:
    """The columns of two opened Parquet files (``pyarrow.parquet.ParquetFile``), the recorded one first."""
    import pyarrow as pa

    label = name.removesuffix(".parquet")
    if rows != fresh.metadata.num_rows or columns != fresh.schema_arrow.names:
        out.append(f"{label} shape: recorded {rows} rows x {len(columns)} columns, "
                   f"now {fresh.metadata.num_rows} x {len(fresh.schema_arrow.names)}"
                   + "".join(f"; missing column {c}" for c in fresh.schema_arrow.names if c not in columns))
        return
    for col in columns:
        b = fresh.read(columns=[col]).column(0)
        try:
            a = recorded.read(columns=[col]).column(0)
        except Exception as exc:
            out.append(f"{label} {col}: unreadable ({_first_line(exc)})")
            continue
        if a.type != b.type:
            out.append(f"{label} {col}: recorded type {a.type}, now {b.type}")
        elif not _same_bits(a, b):
            detail = "values differ"
            if pa.types.is_floating(a.type) or pa.types.is_integer(a.type):
                with np.errstate(all="ignore"):
                    delta = np.abs(a.to_numpy().astype(float) - b.to_numpy().astype(float))
                detail = f"max |difference| {np.nanmax(delta) if np.any(np.isfinite(delta)) else np.nan:.3g}"
            out.append(f"{label} {col}: {detail}")


def _compare_artefact(name: str, old: Path, new: Path, out: list[str]) -> None:
    if name.endswith(".parquet"):
        _compare_parquet(name, old, new, out)
        return
    try:
        recorded = json.loads(read_text(old, JSON_BYTES))
    except Unreadable as exc:
        out.append(str(exc))
        return
    except (OSError, RecursionError, ValueError) as exc:
        out.append(f"{name}: unreadable ({_first_line(exc)})")
        return
    _diff(name.removesuffix(".json"), recorded, json.loads(new.read_text()), out)


def compare(run_dir: Path, recorded: dict, cfg) -> Comparison:
    """Execute ``cfg`` again into a temporary folder and compare it with ``run_dir`` (see the module)."""
    from omegaconf import OmegaConf

    from heli_cli.launch.job import config_hash, execute

    run_dir = Path(run_dir)
    provenance = recorded.get("provenance")
    hash_ok = isinstance(provenance, dict) and provenance.get("config_hash") == config_hash(cfg)
    rerun_cfg = OmegaConf.merge(cfg, {"rerun": {"enabled": False}})  # the recording is not compared
    overrides = recorded.get("overrides")
    overrides = [str(o) for o in overrides] if isinstance(overrides, list) else []
    differences: list[str] = []
    with tempfile.TemporaryDirectory(prefix="heli-verify-") as tmp:
        execute(rerun_cfg, Path(tmp), overrides)
        fresh = json.loads((Path(tmp) / METRICS).read_text())
        if isinstance(fresh.get("error"), str):
            fresh["error"] = fresh["error"].replace(tmp, str(run_dir))
        compared = [k for k in RECORD_FIELDS if k in fresh or k in recorded]
        for key in compared:
            if key not in recorded:
                differences.append(f"{key}: missing from {METRICS} (now {_short(fresh[key])})")
            elif key not in fresh:
                differences.append(f"{key}: recorded {_short(recorded[key])}, not written now")
            else:
                _diff(key, recorded[key], fresh[key], differences)
        for name in ARTEFACTS:
            old, new = run_dir / name, Path(tmp) / name
            if new.exists() and not old.exists():
                differences.append(f"missing {name} (the snapshot's config writes it)")
            elif old.exists() and not new.exists():
                differences.append(f"{name}: recorded, but the snapshot's config does not write it")
            elif new.exists():
                _compare_artefact(name, old, new, differences)
            else:
                continue
            compared.append(name)
    return Comparison(run_dir, hash_ok, differences, compared)
